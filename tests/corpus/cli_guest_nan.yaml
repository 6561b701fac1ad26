about: --guest-m NaN
command:
- run
- shows/catch.yaml
- --guest-m
- NaN
expect:
  message: 'invalid value ''NaN'' for ''--guest-m <GUEST_M>'': must be a number from 1 to 5 m'
  exit: 2
