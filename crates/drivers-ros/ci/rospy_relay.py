#!/usr/bin/python3
"""The rospy peer of the latency bench (ci/bench.sh): in place of the commander, a rospy node
that copies each leader/pose to follower/reference (stamped now, frame iiwa_link_0) from its
subscriber callback. The latency probe then measures rospy's transport and callback dispatch
both ways with nothing else in the path: the number the commander is compared with.

    rospy_relay.py [__name:=...]   (ROS_MASTER_URI etc. from the environment)
"""

import rospy
from geometry_msgs.msg import PoseStamped


def main():
    rospy.init_node("rospy_relay", disable_signals=False)
    pub = rospy.Publisher("follower/reference", PoseStamped, queue_size=1000, tcp_nodelay=True)

    def on_leader(m):
        out = PoseStamped()
        out.header.stamp = rospy.Time.now()
        out.header.frame_id = "iiwa_link_0"
        out.pose = m.pose
        pub.publish(out)

    rospy.Subscriber("leader/pose", PoseStamped, on_leader, queue_size=1000, tcp_nodelay=True)
    rospy.spin()


if __name__ == "__main__":
    main()
