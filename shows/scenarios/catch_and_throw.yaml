# A behaviour test of shows/catch.yaml (run: skyshow test shows/scenarios/catch_and_throw.yaml).
# A ball is predicted to land in the hand; nothing says it was missed, so the
# figure pauses, moves to throw, throws and comes back to wait.
show: ../catch.yaml
steps:
  - {at_s: 0.5, expect: wait}
  - {at_s: 1.0, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 1.1, expect: catch}
  - {at_s: 1.55, expect: settle}
  - {at_s: 1.85, expect: to_throw}
  - {at_s: 2.7, expect: throw}
  - {at_s: 3.5, expect: back}
  - {at_s: 4.5, expect: wait}
