about: 'issue 25 #4: an Art-Net universe over 32767 was refused without a place'
edit:
  - {file: shows/figures/sky.patch.yaml, replace: "universe: 1", with: "universe: 40000"}
command: [run, shows/catch.yaml, --throws, '1', --no-reload, --output, 'sim,artnet:127.0.0.1:9']
expect:
  file: shows/figures/sky.patch.yaml
  at: "universe: 40000"
  message: "universe 40000 does not exist in Art-Net (0 to 32767)"
  exit: 2
