// Partner juggling (shows/juggle.yaml). The juggler throws the balls in a
// fixed colour pattern; perception looks only for the next one.

fn next_color() {
    let pattern = ["green", "red", "yellow"];
    pattern[throws() % 3]
}

fn on_wait() {
    hand_rest();
    fingers(0.1);
    color(next_color());
}

fn catch_tick() {
    if has_catch() && catch_reachable() {
        hand_to_catch();
    }
    if has_catch() && time_to_catch_s() < finger_lead_s {
        fingers(1.0);
    }
}

fn on_throw() {
    // The next ball in the pattern is already on its way.
    color(next_color());
}
