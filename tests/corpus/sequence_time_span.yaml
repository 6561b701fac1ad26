about: 'issue 25 #1: a take spanning more than a day (2e10 s after its first frame)'
link: {take/camera.yaml: '{sandbox}/shows/camera.yaml'}
write:
  take/frames.csv: "t_s,color,depth\n1734000000.0,c/0.png,d/0.png\n1734090000.5,c/1.png,d/1.png\n"
load: sequence
path: take
expect:
  message: "frames.csv: line 3: t_s: the time 1.7340900005e9 s is 90000.5 s after the first frame's: a take spans at most a day"
