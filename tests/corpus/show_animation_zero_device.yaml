about: 'issue 12 #14: an animation replaced by a link to the zero device'
link:
  animations/shrug.yaml: /dev/zero
expect:
  message: 'cannot read animation: it is not a regular file'
