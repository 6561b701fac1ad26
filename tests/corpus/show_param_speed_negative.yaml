about: 'issue 12 #13: speed_mps: -10 passed'
edit:
- file: shows/catch.yaml
  replace: '  settle_s: 0.25'
  with: "  settle_s: 0.25\n  speed_mps: -10"
expect:
  file: shows/catch.yaml
  at: '  speed_mps: -10'
  message: parameter `speed_mps` (_mps) must be from 0 to 100, got -10
  any_col: true
