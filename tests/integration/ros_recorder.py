"""Records what the ROS side of copulacov-ros-bridge shows, for test_ros_bridge.py (run with Debian's
/usr/bin/python3, which has rospy). Until SIGTERM it records every robot's cmd_vel with its arrival time and
the covered share of each OccupancyGrid; on SIGUSR1 it publishes malformed poses (NaN position, a zero
quaternion, a foreign frame), BAD_POSES_PER_KIND of each, on the first robot's pose topic. Writes one JSON
file when it stops.

Every malformed pose reaches the bridge. The ready file is written only once the bridge's subscriber is
connected to this publisher (rospy drops what it publishes before that); the publisher's queue holds all
of them (rospy drops the oldest beyond queue_size); and they are fewer than the bridge's own subscriber
queue holds (roscpp drops the oldest beyond it), with nothing else queued on the topic: ros_loop.py sends
SIGUSR1 while the simulator is frozen. TCP delivers them. (A burst of 15 into queues of 10 while the
simulator published lost its first five, the NaN poses, under load.)"""

import argparse
import json
import math
import signal
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid

parser = argparse.ArgumentParser()
parser.add_argument("--names", required=True, help="comma-separated ROS names of the robots")
parser.add_argument("--grid-topic", default="/copulacov_bridge/coverage")
parser.add_argument("--out", required=True)
parser.add_argument("--ready", required=True, help="file created once every topic delivered a message")
parser.add_argument("--injected", required=True, help="file created once the malformed poses are published")
args = parser.parse_args()
names = args.names.split(",")
KINDS = ("nan", "zero_quaternion", "frame")
BAD_POSES_PER_KIND = 3  # 9 in all: fewer than the bridge's pose subscriber queue (10) holds

stop = threading.Event()
inject = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
signal.signal(signal.SIGINT, lambda *_: stop.set())
signal.signal(signal.SIGUSR1, lambda *_: inject.set())

rospy.init_node("copulacov_test_recorder", disable_signals=True)
lock = threading.Lock()
twists = []  # (wall time, robot, linear.x, angular.z)
grids = []  # (time stamp, covered cells, cells, width, height, resolution, origin x, origin y, frame)


def on_twist(msg, i):
    with lock:
        twists.append((time.time(), i, msg.linear.x, msg.angular.z))


def on_grid(msg):
    data = msg.data
    covered = sum(1 for v in data if v == 100)
    with lock:
        grids.append(
            (
                msg.header.stamp.to_sec(),
                covered,
                len(data),
                msg.info.width,
                msg.info.height,
                msg.info.resolution,
                msg.info.origin.position.x,
                msg.info.origin.position.y,
                msg.header.frame_id,
            )
        )


subscribers = []
for i, name in enumerate(names):
    subscribers.append(rospy.Subscriber(f"/{name}/cmd_vel", Twist, on_twist, i, tcp_nodelay=True))
subscribers.append(rospy.Subscriber(args.grid_topic, OccupancyGrid, on_grid))
bad_poses = rospy.Publisher(f"/{names[0]}/pose", PoseStamped, queue_size=len(KINDS) * BAD_POSES_PER_KIND)

while not stop.is_set():
    with lock:
        ready = grids and {i for _, i, *_ in twists} == set(range(len(names)))
    # The bridge is this publisher's only subscriber (the simulator publishes on the topic, never reads it).
    if ready and bad_poses.get_num_connections() > 0:
        open(args.ready, "w").close()
        break
    time.sleep(0.05)

injected = 0
connections_at_injection = None
while not stop.is_set():
    if inject.is_set():
        inject.clear()
        connections_at_injection = bad_poses.get_num_connections()
        for _ in range(BAD_POSES_PER_KIND):
            for kind in KINDS:
                msg = PoseStamped()
                msg.header.stamp = rospy.Time.now()
                msg.header.frame_id = "elsewhere" if kind == "frame" else "world"
                msg.pose.position.x = math.nan if kind == "nan" else 1.0
                msg.pose.position.y = 1.0
                msg.pose.orientation.w = 0.0 if kind == "zero_quaternion" else 1.0
                bad_poses.publish(msg)
                injected += 1
        open(args.injected, "w").close()
    time.sleep(0.01)

with lock:
    record = {
        "twists": twists,
        "grids": grids,
        "bad_poses_published": injected,
        "bad_pose_connections": connections_at_injection,
    }
with open(args.out, "w") as f:
    json.dump(record, f)
rospy.signal_shutdown("done")
