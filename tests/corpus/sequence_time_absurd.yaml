about: 'issue 25 #1: a frame stamped 1e300 s wrapped the time arithmetic and hung run --fast'
link: {take/camera.yaml: '{sandbox}/shows/camera.yaml'}
write:
  take/frames.csv: "t_s,color,depth\n0.0,c/0.png,d/0.png\n0.033,c/1.png,d/1.png\n1e300,c/2.png,d/2.png\n"
load: sequence
path: take
expect:
  message: "frames.csv: line 4: t_s: the time 1e300 s is further from 0 than a camera's clock goes"
