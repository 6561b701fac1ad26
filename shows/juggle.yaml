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
# The simulated partner this show is written for: a juggler throwing three
# balls (green, red, yellow) in a fixed pattern. `skyshow run` uses it with
# the simulator's camera unless --profile says otherwise.
partner:
  profile: juggler
initial: wait
fallback: wait

params:
  finger_lead_s: 0.12
  # The throw starts this long after the predicted catch: the fingers have
  # gripped the ball, and no longer (paper II-H: just enough time).
  throw_after_catch_s: 0.05

animations:
  juggle_throw: ../animations/juggle_throw.yaml

states:
  wait:
    enter: on_wait
    gaze: ball
    on:
      - {event: ball_incoming, to: catch}
      # A ball that came in while the figure was busy (throwing).
      - {guard: "has_catch() && time_to_catch_s() > 0.1", to: catch}

  catch:
    tick: catch_tick
    gaze: ball
    on:
      # The figure believes it holds the ball from the catch time
      # (`ball_in_hand()`): no throw with an empty hand, and a ball seen
      # leaving the hand before the throw is the next ball's turn.
      - {event: ball_dropped, to: lost}
      - {after_catch_s: throw_after_catch_s, guard: "ball_in_hand()", to: throw}
      - {after_catch_s: throw_after_catch_s, to: lost}
      - {event: throw_ended, to: lost}

  # The ball was not caught: no miss animation (II-H), the next ball.
  lost:
    enter: on_lost
    gaze: ball
    tags: [miss]
    on:
      - {after_s: 0.0, to: wait}

  throw:
    enter: on_throw
    play: [juggle_throw]
    gaze: ball
    tags: [caught]
    on:
      - {event: animation_done, to: wait}
