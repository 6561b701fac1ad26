# yaml-language-server: $schema=../docs/schema/camera.schema.json
#
# The RGB-D camera: its intrinsics and where it stands (docs/PERCEPTION.md,
# docs/HARDWARE.md). An ASUS Xtion PRO LIVE class camera (640x480 at 30 Hz,
# focal length about 570 px, REFERENCE.md) to the figure's left at
# (1.3, 2.75, 1.95) m, looking at (1.25, 0.0, 1.55) m: it sees the thrower,
# the flight and the catching hand. The simulator renders from this camera,
# the ball pipeline back-projects through it and the prediction stage shapes
# its noise along its rays; for a real camera, measure its pose (or let
# `skyshow calibrate` find the catching plane in its frame) and write it here.
#
# camera_to_world: camera coordinates (x right, y down, z forward, OpenCV's)
# to the world frame (metres, z up, origin on the floor under the figure).
width: 640
height: 480
fx: 570.0
fy: 570.0
cx: 319.5
cy: 239.5
depth_unit_m: 0.001
fps: 30.0
camera_to_world:
  - [-0.9998347517133228, 0.002616232193245285, -0.01798956907402888, 1.3]
  - [0.01817881366751498, 0.1438927706284905, -0.9894262990715874, 2.75]
  - [0.0, -0.9895898270950282, -0.14391655259223088, 1.95]
  - [0.0, 0.0, 0.0, 1.0]
