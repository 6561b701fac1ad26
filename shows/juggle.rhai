// Partner juggling (shows/juggle.yaml). The juggler throws the balls in a
// fixed colour pattern; perception looks only for the next one.

// The colour of ball number `n` (from 0) in the juggler's pattern.
fn color_of(n) {
    let pattern = ["green", "red", "yellow"];
    pattern[n % 3]
}

// The ball after the last one the tracker started (`throws()` counts them).
fn next_color() {
    color_of(throws())
}

fn on_wait() {
    hand_rest();
    fingers(0.1);
}

// A ball was lost: look for the one after it (which may be in the air
// already, then it is the tracker's latest throw).
fn on_lost() {
    if has_catch() {
        color(color_of(throws() - 1));
    } else {
        color(next_color());
    }
}

fn catch_tick() {
    import "lib/catching" as catching;
    catching::follow_and_grip(finger_lead_s);
}

fn on_throw() {
    // The next ball in the pattern is already on its way.
    color(next_color());
}
