"""pinswarm runs as ROS 2 messages: the MCAP export and the live Foxglove server (docs/foxglove.md).

``topics`` (the channel table) and ``messages`` (record -> message dicts) are pure Python / numpy;
``cdr`` and ``mcap_file`` need ``mcap`` / ``mcap-ros2-support``, ``live`` needs ``foxglove-sdk``; all three
are imported only by the commands that use them.
"""
