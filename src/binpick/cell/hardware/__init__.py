"""Hardware adapters behind :class:`~binpick.cell.interface.Cell`: camera sources (a folder of recorded
frames, OpenCV ``VideoCapture``, Intel RealSense), a Universal Robots arm through ``ur_rtde`` (or a dry-run
transport that records what would be sent), and :class:`~binpick.cell.hardware.hardware_cell.HardwareCell`,
which puts them together. The RealSense and UR drivers are optional extras (``binpick[realsense]``,
``binpick[ur]``) imported only when a cell uses them."""
