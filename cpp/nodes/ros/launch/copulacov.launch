<!-- The copulacov team under ROS 1: copulacov-ros-bridge, one copulacov-robot per robot (real time) and, with
     sim:=true, copulacov-ros-unicycle-sim in place of the real robots and motion capture (docs/ros.md).

       roslaunch copulacov copulacov.launch scenario:=/abs/path/experiment1.toml robots:=3 sim:=true

     `robots` must be the scenario's robot count (the bridge warns about robots it never hears from).
     Real robots: sim:=false, and point pose_topic/cmd_vel_topic at the mocap driver and the bases.
     Signed messages (docs/security.md): keys:=DIR, the folder that `copulacov keys` made with its bridge option
     (docs/ros.md); the bridge signs with DIR/keys/bridge.key and robot k with DIR/keys/robotK.key. -->
<launch>
  <arg name="scenario" doc="scenario TOML file (absolute path)"/>
  <arg name="robots" default="0" doc="number of robots in the scenario (needed with start_robots)"/>
  <arg name="start_robots" default="true" doc="start the copulacov-robot processes here (false: they run elsewhere)"/>
  <arg name="sim" default="false" doc="run copulacov-ros-unicycle-sim instead of real robots and motion capture"/>
  <arg name="frame_id" default="world" doc="frame of the poses, the coverage grid and the markers"/>
  <arg name="pose_topic" default="/{name}/pose" doc="PoseStamped topic per robot; {name} = the robot's ros_name"/>
  <arg name="cmd_vel_topic" default="/{name}/cmd_vel" doc="Twist topic per robot"/>
  <arg name="lcm_url" default="udpm://239.255.76.67:7667?ttl=0&amp;recv_buf_size=4194304"
       doc="LCM URL of poses, commands and status (ttl=0: this computer only; ttl=1 for a lab network)"/>
  <arg name="map_lcm_url" default="udpm://239.255.76.67:7668?ttl=0&amp;recv_buf_size=4194304"
       doc="LCM URL of the robots' map synchronisation"/>
  <arg name="stale_timeout_s" default="0.2" doc="a robot whose pose is older than this stops"/>
  <arg name="keys" default="" doc="the team's keys, from copulacov keys with its bridge option: DIR with team.toml and keys/; empty: unsigned"/>
  <arg name="insecure" default="false" doc="true: run unsigned even when an LCM URL has ttl > 0"/>

  <node name="copulacov_bridge" pkg="copulacov" type="copulacov-ros-bridge" output="screen" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="pose_topic" value="$(arg pose_topic)"/>
    <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
    <param name="lcm_url" value="$(arg lcm_url)"/>
    <param name="map_lcm_url" value="$(arg map_lcm_url)"/>
    <param name="stale_timeout_s" value="$(arg stale_timeout_s)"/>
    <param if="$(eval arg('keys') != '')" name="team_file" value="$(arg keys)/team.toml"/>
    <param if="$(eval arg('keys') != '')" name="key_file" value="$(arg keys)/keys/bridge.key"/>
    <param name="insecure" value="$(arg insecure)"/>
  </node>

  <include if="$(arg start_robots)" file="$(dirname)/robots.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="count" value="$(arg robots)"/>
    <arg name="lcm_url" value="$(arg lcm_url)"/>
    <arg name="map_lcm_url" value="$(arg map_lcm_url)"/>
    <arg name="stale_timeout_s" value="$(arg stale_timeout_s)"/>
    <arg name="keys" value="$(arg keys)"/>
    <arg name="insecure" value="$(arg insecure)"/>
  </include>

  <node if="$(arg sim)" name="copulacov_unicycle_sim" pkg="copulacov" type="copulacov-ros-unicycle-sim"
        output="screen" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="pose_topic" value="$(arg pose_topic)"/>
    <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
  </node>
</launch>
