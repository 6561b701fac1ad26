about: predict on a link to the zero device
link:
  meas.csv: /dev/zero
command:
- predict
- meas.csv
- --plane-z-m
- '1.7'
expect:
  message: cannot read
  exit: 2
