#!/usr/bin/python3
"""Writes a bag with python3-rosbag (a writer independent of the rosbag C++ API), for
test_ros_bag. Every value follows a formula that the C++ test recomputes (see PyBagTruth in
test_ros_bag.cpp); keep both in step.

usage: write_bag.py OUT.bag closed|unindexed|tf_cycle|nan_angle|beam_count|map_inf
  closed     a normal bag (the writer is closed, so it has its index)
  unindexed  the recording is cut off as if the recorder died: data flushed, never closed
  tf_cycle   closed, /tf_static also has laser -> base_link (a cycle with base_link -> laser)
  nan_angle  closed, the 4th scan's angle_min is NaN
  beam_count closed, the 6th scan has 86 ranges (the others 100)
  map_inf    closed, with a /map OccupancyGrid of infinite resolution
"""
import os
import sys

import rosbag
import rospy
from geometry_msgs.msg import Transform, TransformStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from tf2_msgs.msg import TFMessage

T0_NS = 100 * 10**9


def stamp(ns):
    return rospy.Time(ns // 10**9, ns % 10**9)


def main():
    out, mode = sys.argv[1], sys.argv[2]
    bag = rosbag.Bag(out, 'w', compression='bz2' if mode == 'closed' else 'none')

    tf = TFMessage()
    t = TransformStamped()
    t.header.stamp = stamp(T0_NS)
    t.header.frame_id = 'base_link'
    t.child_frame_id = 'laser'
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = 0.1, 0.0, 0.3
    t.transform.rotation.w = 1.0
    tf.transforms.append(t)
    t = TransformStamped()
    t.header.stamp = stamp(T0_NS)
    t.header.frame_id = 'base_link'
    t.child_frame_id = 'camera_depth_optical_frame'
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = 0.2, 0.05, 0.25
    (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
     t.transform.rotation.w) = (-0.5, 0.5, -0.5, 0.5)
    tf.transforms.append(t)
    if mode == 'tf_cycle':
        t = TransformStamped()
        t.header.stamp = stamp(T0_NS)
        t.header.frame_id = 'laser'
        t.child_frame_id = 'base_link'
        t.transform.rotation.w = 1.0
        tf.transforms.append(t)
    bag.write('/tf_static', tf, stamp(T0_NS))

    for k in range(40):
        ns = T0_NS + k * 25 * 10**6
        s = LaserScan()
        s.header.stamp = stamp(ns)
        s.header.frame_id = 'laser'
        s.angle_min = -2.0944
        s.angle_increment = 0.004363
        s.angle_max = s.angle_min + 99 * s.angle_increment
        s.range_min = 0.02
        s.range_max = 30.0
        s.ranges = [0.5 + 0.01 * i + 0.001 * k for i in range(100)]
        s.ranges[7] = float('inf')
        s.ranges[9] = float('nan')
        if mode == 'nan_angle' and k == 3:
            s.angle_min = float('nan')
        if mode == 'beam_count' and k == 5:
            s.ranges = s.ranges[:86]
        bag.write('/scan', s, stamp(ns + 1000))

    for k in range(20):
        ns = T0_NS + k * 50 * 10**6
        o = Odometry()
        o.header.stamp = stamp(ns)
        o.header.frame_id = 'odom'
        o.child_frame_id = 'base_link'
        o.pose.pose.position.x = 0.1 * k
        o.pose.pose.position.y = 0.05 * k
        import math
        yaw = 0.01 * k
        o.pose.pose.orientation.z = math.sin(yaw / 2)
        o.pose.pose.orientation.w = math.cos(yaw / 2)
        o.twist.twist.linear.x = 0.2
        o.twist.twist.angular.z = 0.1
        bag.write('/odom', o, stamp(ns + 2000))

    for k in range(5):
        ns = T0_NS + k * 33 * 10**6
        info = CameraInfo()
        info.header.stamp = stamp(ns)
        info.header.frame_id = 'camera_depth_optical_frame'
        info.width, info.height = 4, 3
        info.distortion_model = 'plumb_bob'
        info.D = [0.1, -0.2, 0.001, 0.002, 0.05]
        info.K = [300.0, 0.0, 1.5, 0.0, 301.0, 1.0, 0.0, 0.0, 1.0]
        info.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
        info.P = [300.0, 0.0, 1.5, 0.0, 0.0, 301.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        bag.write('/camera/depth/camera_info', info, stamp(ns))
        img = Image()
        img.header = info.header
        img.width, img.height = 4, 3
        img.encoding = '16UC1'
        img.is_bigendian = 0
        img.step = 8
        data = bytearray()
        for p in range(12):
            v = 1000 + 10 * k + p
            data += bytes([v & 0xff, v >> 8])
        img.data = bytes(data)
        bag.write('/camera/depth/image_rect_raw', img, stamp(ns))

    for k in range(10):
        ns = T0_NS + k * 100 * 10**6 + 5
        c = Twist()
        c.linear.x = 0.01 * k
        c.angular.z = -0.02 * k
        bag.write('/cmd_vel', c, stamp(ns))

    if mode == 'map_inf':
        g = OccupancyGrid()
        g.header.stamp = stamp(T0_NS)
        g.header.frame_id = 'map'
        g.info.resolution = float('inf')
        g.info.width, g.info.height = 4, 3
        g.info.origin.orientation.w = 1.0
        g.data = [0] * 12
        bag.write('/map', g, stamp(T0_NS))

    if mode == 'unindexed':
        bag.flush()
        os._exit(0)  # the recorder dies: no index is ever written
    bag.close()


if __name__ == '__main__':
    main()
