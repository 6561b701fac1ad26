about: 'issue 12 #17: --output "" ran with no output at all'
command:
- run
- shows/catch.yaml
- --fast
- --throws
- '1'
- --output
- ''
expect:
  message: 'no output given (expected `sim`, `log:FILE`, `artnet:HOST[:PORT]`, `sacn[:UNIVERSE][@HOST[:PORT]]`, `ros2[:TOPIC]`, `ros2-trajectory:TOPIC`, several joined by commas)'
  exit: 2
