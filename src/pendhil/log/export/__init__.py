"""A session in other tools' formats.

:mod:`.canfiles` (``pendhil log export``: CAN formats, tables, bag, layout), :mod:`.canlog`
(the CAN log file a recording also writes live, python-can's formats), :mod:`.tables`
(Parquet/CSV with units and metadata), :mod:`.ros2` (a rosbag2 bag), :mod:`.ros2pkg` (the
``pendhil_msgs`` interface package: ``python -m pendhil.log.export.ros2pkg
ros2/pendhil_msgs``), :mod:`.layout` (the session's Foxglove layout).
"""
