# yaml-language-server: $schema=../docs/schema/show.schema.json
#
# Partner juggling, three balls, one hand each (paper II-H): the catch show's
# cycle sped up. The colour mask follows the balls' fixed pattern so only the
# incoming ball is tracked; no missed-ball animations; no settling pause; a
# shortened throw, started as soon as the ball is in the hand.

show: juggle
figure: figures/sky.yaml
calibration: calibration.yaml
perception: perception.yaml
script: juggle.rhai
colors: [green]
initial: wait
fallback: wait

params:
  finger_lead_s: 0.03
  # Give up on a ball this long after its predicted catch.
  catch_timeout_s: 0.3

animations:
  juggle_throw: ../animations/juggle_throw.yaml

states:
  wait:
    enter: on_wait
    gaze: ball
    on:
      - {event: ball_incoming, to: catch}

  catch:
    tick: catch_tick
    gaze: ball
    on:
      - {after_catch_s: 0.05, to: throw}
      - {event: throw_ended, to: wait}

  throw:
    enter: on_throw
    play: [juggle_throw]
    gaze: ball
    on:
      - {event: animation_done, to: wait}
