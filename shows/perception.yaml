# yaml-language-server: $schema=../docs/schema/perception.schema.json
#
# The ball pipeline's settings (paper II-B): the depth window that removes
# the foreground and background, and the balls' colours as HSV ranges in
# OpenCV's scale (H 0-180, S and V 0-255). A colour may have several ranges
# (red wraps around H = 0). docs/PERCEPTION.md explains each step.

ball_diameter_m: 0.07
depth_near_m: 1.0
depth_far_m: 3.6
colors:
  red:
    hsv:
      - [0, 130, 60, 8, 255, 255]
      - [172, 130, 60, 180, 255, 255]
  green:
    hsv:
      - [45, 110, 50, 75, 255, 255]
  yellow:
    hsv:
      - [22, 120, 80, 34, 255, 255]
