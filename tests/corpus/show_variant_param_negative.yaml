about: a variant that sets a time negative (not its own load)
edit:
- file: shows/catch.yaml
  replace: '      finger_lead_s: 0.0'
  with: '      finger_lead_s: -2'
expect:
  file: shows/catch.yaml
  at: '      finger_lead_s: -2'
  message: 'variant `paper`: parameter `finger_lead_s` (_s) must be from 0 to 3600, got -2'
  any_col: true
