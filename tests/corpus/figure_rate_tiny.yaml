about: 'issue 12 #3: control_rate_hz 0.4 panicked (divide by zero)'
edit:
- file: shows/figures/sky.yaml
  replace: 'control_rate_hz: 30'
  with: 'control_rate_hz: 0.4'
expect:
  file: shows/figures/sky.yaml
  at: 'control_rate_hz: 0.4'
  message: control_rate_hz must be a whole number
