about: 'issue 25 #1: frame times that go back are refused at their line'
link: {take/camera.yaml: '{sandbox}/shows/camera.yaml'}
write:
  take/frames.csv: "t_s,color,depth\r\n0.0,c/0.png,d/0.png\r\n0.033,c/1.png,d/1.png\r\n0.02,c/2.png,d/2.png\r\n"
load: sequence
path: take
expect:
  message: "frames.csv: line 4: t_s: the time 0.02 s is not after the previous frame's (0.033 s)"
