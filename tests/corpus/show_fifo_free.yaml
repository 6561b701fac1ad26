about: a show file that is a folder
path: shows/figures
expect:
  message: 'cannot read show file: it is not a regular file'
