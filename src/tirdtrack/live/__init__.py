"""The tracker live on a robot: ``tirdtrack follow``.

Sources (:mod:`.sources`: bags, MCAP, sequence folders, video) are replayed at their real rate
by the loop (:mod:`.loop`), which tracks the newest frame, drops and counts the ones it cannot
keep up with, and hands every result to publishers: an MCAP recording and a live Foxglove
WebSocket server with Foxglove schemas (:mod:`.foxglove_out`), a ROS 2 bag (:mod:`.ros2_out`)
and a live ROS 2 link over Zenoh, the transport of ``rmw_zenoh`` (:mod:`.zenoh_out`), both with
standard ROS 2 messages (:mod:`.ros2_msgs`). The target's 3D position in the camera and robot
frames comes from :mod:`.pose`.

This package sits above ``track/`` (it may import core, config, io, convert, models, track).
"""
