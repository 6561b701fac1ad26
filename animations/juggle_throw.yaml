# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The shortened juggling throw (paper II-H): the catch show's to_throw, throw
# and from_throw (2.3 s) squeezed into 0.95 s. Straight from the catch the
# arm swings down and back to the throwing position (0.4 s), swings forward
# with the shoulder, elbow and wrist together (0.3 s) while the fingers open,
# brakes, and returns to the ready pose (0.25 s) in time for the next ball.
# The ball reaches the partner 2.5 m away (skyshow experiment juggle).
duration_s: 0.95
blend_s: 0.05
tracks:
  l_shoulder_flex: [{t_s: 0.0, value_rad: 0.55}, {t_s: 0.4, value_rad: -0.6, ease: in_out}, {t_s: 0.7, value_rad: 0.6, ease: in}, {t_s: 0.78, value_rad: 0.6}, {t_s: 0.95, value_rad: 0.55, ease: in_out}]
  l_elbow_flex:    [{t_s: 0.0, value_rad: 1.05}, {t_s: 0.4, value_rad: 0.0, ease: in_out}, {t_s: 0.7, value_rad: 0.8, ease: in}, {t_s: 0.78, value_rad: 0.8}, {t_s: 0.95, value_rad: 1.05, ease: in_out}]
  l_wrist_flex:    [{t_s: 0.0, value_rad: -0.15}, {t_s: 0.4, value_rad: -0.8, ease: in_out}, {t_s: 0.7, value_rad: 0.4, ease: in}, {t_s: 0.78, value_rad: 0.4}, {t_s: 0.95, value_rad: -0.15, ease: in_out}]
  left_fingers: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.59, value_rad: 1.4}, {t_s: 0.67, value_rad: 0.2}, {t_s: 0.95, value_rad: 0.16}]
