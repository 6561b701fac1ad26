about: 'issue 12 #14: a figure file replaced by a link to the zero device was read until memory ran out'
link:
  shows/figures/sky.yaml: /dev/zero
expect:
  message: 'it is not a regular file (a folder, a device or a FIFO: it leads to /dev/zero)'
