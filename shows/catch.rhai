// The catch show's behaviour (shows/catch.yaml). Parameters from the show
// file are constants here (finger_lead_s, settle_s, ...).

fn on_wait() {
    hand_rest();
    fingers(0.1);
}

fn on_catch() {
    log("ball incoming");
}

// While the predicted catch point is reachable, move the hand there; the
// prediction itself stops changing 66 ms before the catch. Close the
// fingers at the predicted catch time.
fn catch_tick() {
    if has_catch() && catch_reachable() {
        hand_to_catch();
    }
    if has_catch() && time_to_catch_s() < finger_lead_s {
        fingers(1.0);
    }
}

fn on_throw() {
    log("throwing back");
}

fn on_missed() {
    fingers(0.1);
    hand_rest();
}
