about: 'issue 12 #14: an animation replaced by a link to the zero device'
link:
  animations/shrug.yaml: /dev/zero
expect:
  file: shows/catch.yaml
  at: 'shrug: ../animations/shrug.yaml'
  message: 'animation `shrug`: cannot read'
  any_col: true
