about: an unknown ball colour
edit:
- file: shows/catch.yaml
  replace: 'colors: [red]'
  with: 'colors: [purple]'
expect:
  file: shows/catch.yaml
  at: 'colors: [purple]'
  message: 'unknown ball colour `purple` (known: green, red, yellow)'
  any_col: true
