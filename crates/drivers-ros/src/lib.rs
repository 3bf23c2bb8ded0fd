//! ROS1 nodes (rosrust) around the controller: leader bridge, commander, RULA node, follower, leader simulator.
