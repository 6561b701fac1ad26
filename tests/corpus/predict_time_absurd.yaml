about: 'issue 25 #1: measurement times obey the rule of every frame time'
write:
  meas.csv: "t_s,x_m,y_m,z_m\n0.0,2.0,0.3,1.5\n1e300,2.0,0.3,1.5\n"
command: [predict, meas.csv, --plane-z-m, '1.7']
expect:
  message: "meas.csv: line 3: t_s: the time 1e300 s is further from 0 than a camera's clock goes"
  exit: 2
