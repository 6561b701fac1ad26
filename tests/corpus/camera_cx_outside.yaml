about: a principal point outside the image
write:
  seq/camera.yaml: 'width: 640

    height: 480

    fx: 570.0

    fy: 570.0

    cx: 9000

    cy: 239.5

    depth_unit_m: 0.001

    camera_to_world: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

    fps: 30

    '
load: camera
path: seq/camera.yaml
expect:
  message: cx (the principal point) must be inside the image, 0 to 640 px, got 9000
