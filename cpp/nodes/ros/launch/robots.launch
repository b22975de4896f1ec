<!-- copulacov-robot processes id, id + 1, ..., count - 1 (real time), included recursively by copulacov.launch. -->
<launch>
  <arg name="scenario"/>
  <arg name="count"/>
  <arg name="id" default="0"/>
  <arg name="lcm_url"/>
  <arg name="map_lcm_url"/>
  <arg name="stale_timeout_s"/>
  <arg name="keys" default=""/>
  <arg name="insecure" default="false"/>
  <arg name="signing" value="$(eval ('--team ' + arg('keys') + '/team.toml --key ' + arg('keys') + '/keys/robot' + str(arg('id')) + '.key') if arg('keys') else ('--insecure' if arg('insecure') else ''))"/>

  <node name="copulacov_robot_$(arg id)" pkg="copulacov" type="copulacov-robot" output="screen" required="true"
        args="--scenario $(arg scenario) --robot $(arg id) --mode realtime --stale-timeout-s $(arg stale_timeout_s) --lcm-url '$(arg lcm_url)' --map-lcm-url '$(arg map_lcm_url)' $(arg signing)"/>

  <include if="$(eval arg('id') + 1 &lt; arg('count'))" file="$(dirname)/robots.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="count" value="$(arg count)"/>
    <arg name="id" value="$(eval arg('id') + 1)"/>
    <arg name="lcm_url" value="$(arg lcm_url)"/>
    <arg name="map_lcm_url" value="$(arg map_lcm_url)"/>
    <arg name="stale_timeout_s" value="$(arg stale_timeout_s)"/>
    <arg name="keys" value="$(arg keys)"/>
    <arg name="insecure" value="$(arg insecure)"/>
  </include>
</launch>
