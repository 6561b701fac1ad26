about: 'issue 12 #3: 1e308 never advanced the clock; 1e6 wrote 1.2 GB of log a minute'
edit:
- file: shows/figures/sky.yaml
  replace: 'control_rate_hz: 30'
  with: 'control_rate_hz: 1e6'
expect:
  file: shows/figures/sky.yaml
  at: 'control_rate_hz: 1e6'
  message: control_rate_hz must be a whole number
