# A behaviour test of shows/catch.yaml's memory: its var
# `misses_in_row_count` counts the misses since the last catch, and the third
# in a row plays the bigger reaction, `dismayed`, instead of an apology.
show: ../catch.yaml
steps:
  - {at_s: 1.0, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 1.6, event: ball_below_plane}
  - {at_s: 1.9, expect: missed}
  - {at_s: 4.0, expect: apologise}
  - {at_s: 6.0, expect: wait}
  - {at_s: 6.5, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 7.1, event: ball_below_plane}
  - {at_s: 7.4, expect: missed}
  - {at_s: 9.5, expect: apologise}
  - {at_s: 11.5, expect: wait}
  - {at_s: 12.0, throw: {catch_in_s: 0.5, x_m: 0.49, y_m: 0.28}}
  - {at_s: 12.6, event: ball_below_plane}
  - {at_s: 12.9, expect: missed}
  - {at_s: 15.0, expect: dismayed}
  - {at_s: 18.5, expect: wait}
