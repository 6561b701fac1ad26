about: 'issue 25 #2: an 8-bit channel over -100..100 rad was accepted; rounding put l_thumb 0.39 rad past its limit on the wire'
edit:
  - {file: shows/figures/sky.patch.yaml, replace: "l_thumb: {address: 15}", with: "l_thumb: {address: 15, bits: 8, min_rad: -100, max_rad: 100}"}
command: [run, shows/catch.yaml, --throws, '1', --no-reload, --output, 'sim,artnet:127.0.0.1:9']
expect:
  file: shows/figures/sky.patch.yaml
  at: "bits: 8"
  message: "an 8-bit channel over -100 to 100 rad moves in steps of 0.784"
  exit: 2
