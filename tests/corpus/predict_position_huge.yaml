about: predict on a measurement 1e300 m away
write:
  meas.csv: 't_s,x_m,y_m,z_m

    0.0,2.0,0.3,1.5

    0.033,1e300,0.3,1.5

    '
command:
- predict
- meas.csv
- --plane-z-m
- '1.7'
expect:
  message: 'line 3: a position of 1e300 m is beyond the 100 m a camera sees'
  exit: 2
