about: 'issue 12 #3: a non-integer rate let setpoints exceed velocity limits by 1.7%'
edit:
- file: shows/figures/sky.yaml
  replace: 'control_rate_hz: 30'
  with: 'control_rate_hz: 29.5'
expect:
  file: shows/figures/sky.yaml
  at: 'control_rate_hz: 29.5'
  message: control_rate_hz must be a whole number of ticks per second from 1 to 200
