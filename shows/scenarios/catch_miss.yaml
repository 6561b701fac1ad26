# A behaviour test of shows/catch.yaml: a ball seen below the catching plane
# after the catch plays a miss animation, then the figure waits again; a ball
# seen behind it looks backwards.
show: ../catch.yaml
steps:
  - {at_s: 1.0, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 1.1, expect: catch}
  - {at_s: 1.6, event: ball_below_plane}
  - {at_s: 1.9, expect: missed}
  - {at_s: 4.0, expect: wait}
  - {at_s: 5.0, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 5.2, event: ball_behind}
  - {at_s: 5.3, expect: missed_behind}
  - {at_s: 8.0, expect: wait}
