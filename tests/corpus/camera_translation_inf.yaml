about: 'issue 12 #13: camera.yaml translation infinite'
write:
  seq/camera.yaml: 'width: 640

    height: 480

    fx: 570.0

    fy: 570.0

    cx: 319.5

    cy: 239.5

    depth_unit_m: 0.001

    camera_to_world: [[1, 0, 0, .inf], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

    fps: 30

    '
load: camera
path: seq/camera.yaml
expect:
  file: seq/camera.yaml
  at: camera_to_world
  message: must be a finite number, got inf
  any_col: true
