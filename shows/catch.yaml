# yaml-language-server: $schema=../docs/schema/show.schema.json
#
# Playing catch (Kober, Glisson, Mistry 2012, section II-D to II-G, Fig. 5):
# wait for a ball, catch it, move to the throwing position, throw it back
# (aimed at the guest's measured distance), return; a missed ball plays one
# of three animations at random, a ball behind the figure a look backwards,
# and then the miss is owned: an apology if the ball was within reach, an
# encouragement if the throw was out of reach. The torso twists to reach
# catch points beside the arm's region (beyond the paper). Edit it while `skyshow run`
# runs: the engine reloads it on save (docs/TUTORIAL.md).

show: catch
figure: figures/sky.yaml
calibration: calibration.yaml
perception: perception.yaml
script: catch.rhai
colors: [red]
initial: wait
fallback: wait

params:
  # Close the fingers this long before the predicted catch: Sky's fingers
  # take about 0.18 s to reach a grip (8 rad/s, the valve lag, one setpoint
  # interpolation), and a ball that lands in the open palm pops out again
  # within about 0.15 s.
  finger_lead_s: 0.12
  # The figure stops briefly after the catch before looking for a miss (II-G-2).
  settle_s: 0.25
  # A ball that flies out of the camera's sight after the catch time is a
  # miss (beyond the paper); false: only the paper's two cues (II-G-2).
  miss_when_lost: true
  # The throw aims at the guest (beyond the paper, II-F): played at full
  # speed it reaches a guest this far away; a nearer guest gets it slower
  # (the throw's reach grows with the square of its speed).
  throw_full_m: 2.6
  # The slowest the throw is played.
  throw_rate_min_frac: 0.6
  # How far the torso may twist to bring a catch point the arm cannot reach
  # within reach (beyond the paper, which used the arm alone).
  twist_max_rad: 0.3

vars: {misses_in_row_count: 0}   # misses since the last catch: the third plays `dismay`
animations:
  dismay: ../animations/dismay.yaml
  shrug: ../animations/shrug.yaml
  head_shake: ../animations/head_shake.yaml
  look_down: ../animations/look_down.yaml
  look_behind: ../animations/look_behind.yaml
  to_throw: ../animations/to_throw.yaml
  throw: ../animations/throw.yaml
  from_throw: ../animations/from_throw.yaml
  apologise: ../animations/apologise.yaml
  encourage: ../animations/encourage.yaml

# Transitions several states share are written once, on a group: a group's
# transitions are tried before its members' own (an incoming ball
# interrupts whatever the figure is doing while it waits or owns a miss).
groups:
  # Ready for the next ball: waiting, or owning a miss.
  ready:
    states: [wait, missing, owning_it]
    on:
      - {event: ball_incoming, to: catch}
  # A miss, seen: the animation plays, then the figure owns it: an apology
  # if the ball was within reach, an encouragement if it was not.
  missing:
    states: [missed, missed_behind]
    tags: [miss]
    on:
      - {event: animation_done, guard: "misses_in_row_count >= 3", to: dismayed, set: {misses_in_row_count: 0}}
      - {event: animation_done, guard: "catch_was_reachable()", to: apologise}
      - {event: animation_done, to: encourage}
  owning_it:
    states: [apologise, encourage, dismayed]
    on:
      - {event: animation_done, to: wait}
  # From the catch to the throw, a ball seen behind the figure is a miss,
  # and so is a ball the figure believed it held seen leaving the hand (no
  # throw with an empty hand).
  holding:
    states: [catch, after_the_catch]
    on:
      - {event: ball_behind, to: missed_behind}
      - {event: ball_dropped, to: missed}
  # After the catch time, so is a ball that flew out of sight.
  after_the_catch:
    states: [settle, to_throw]
    on:
      - {event: ball_lost, guard: "miss_when_lost", to: missed}

states:
  wait:
    enter: on_wait
    gaze: user
    body_follows: true
    on:
      # A ball that came in while the figure was busy (throwing).
      - {guard: "has_catch() && time_to_catch_s() > 0.1", to: catch}
      # A ball seen lying in the palm (one that fell back into it): tip it
      # out, or it would hide every new throw from the camera.
      - {guard: "!has_catch() && ball_seen() && ball_x() < 0.9 && ball_z() > catch_plane_z() - 0.3", to: empty_hand}

  catch:
    enter: on_catch
    tick: catch_tick
    exit: on_catch_end
    gaze: ball
    on:
      - {after_catch_s: 0.0, to: settle}
      - {event: throw_ended, to: settle}

  # The figure stops briefly after the catch before it looks for a miss.
  settle:
    on:
      - {after_s: settle_s, guard: "miss_when_lost && ball_lost()", to: missed}
      - {after_s: settle_s, guard: "ball_below_plane()", to: missed}
      - {after_s: settle_s, guard: "ball_behind()", to: missed_behind}
      - {after_s: settle_s, to: to_throw}

  to_throw:
    enter: on_to_throw
    play: [to_throw]
    gaze: user
    on:
      - {event: animation_done, to: throw}

  # The figure believes it holds the ball: it throws it back.
  throw:
    enter: on_throw
    gaze: user
    tags: [caught]
    set_on_enter: {misses_in_row_count: 0}
    on:
      - {event: animation_done, to: back}

  back:
    play: [from_throw]
    on:
      - {event: animation_done, to: wait}

  # The two misses differ only in what they play (their group says the rest).
  missed:
    enter: on_missed
    set_on_enter: {misses_in_row_count: "misses_in_row_count + 1"}
    play_one_of: [shrug, head_shake, look_down]

  missed_behind:
    enter: on_missed
    set_on_enter: {misses_in_row_count: "misses_in_row_count + 1"}
    play: [look_behind]

  # Turn the palm over for a moment: no ball stays in it.
  empty_hand:
    enter: on_missed
    on:
      - {after_s: 0.6, to: wait}

  # The ball came within reach: the figure's own miss.
  apologise:
    enter: palm_up
    play: [apologise]
    gaze: user

  dismayed:
    play: [dismay]

  # The throw was out of reach: invite another, to the palm.
  encourage:
    enter: palm_up
    play: [encourage]
    gaze: user

# `skyshow run shows/catch.yaml --variant paper` and `skyshow experiment
# catch --config paper`: the paper's method, with its timings (fingers close
# at the predicted catch time, II-E).
variants:
  paper:
    estimator: paper
    ik: linear
    params:
      finger_lead_s: 0.0
      miss_when_lost: false
      twist_max_rad: 0.0
