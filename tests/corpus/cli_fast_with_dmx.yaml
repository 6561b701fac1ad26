about: 'issue 25 #2: --fast sent a tick of motion many times a tick of a networked figure'
command: [run, shows/catch.yaml, --fast, --throws, '1', --output, 'log:x.jsonl,sacn:127.0.0.1:9']
expect:
  message: "--fast runs on simulated time, and the figure behind `sacn:127.0.0.1:9` moves in real time"
  exit: 2
