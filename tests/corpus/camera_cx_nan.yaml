about: 'issue 12 #13: camera.yaml cx NaN'
write:
  seq/camera.yaml: 'width: 640

    height: 480

    fx: 570.0

    fy: 570.0

    cx: .nan

    cy: 239.5

    depth_unit_m: 0.001

    camera_to_world: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

    fps: 30

    '
load: camera
path: seq/camera.yaml
expect:
  file: seq/camera.yaml
  at: 'cx: .nan'
  message: '`cx` must be a finite number, got NaN'
  any_col: true
