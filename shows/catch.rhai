// The catch show's behaviour (shows/catch.yaml). Parameters from the show
// file are constants here (finger_lead_s, settle_s, ...).

fn on_wait() {
    palm_up();
    allow_twist(0.0);
    hand_rest();
    fingers(0.1);
}

fn on_catch() {
    palm_up();
    allow_twist(twist_max_rad);
    log("ball incoming");
}

// Follow the predicted catch point and close the fingers `finger_lead_s`
// before the catch (shared with the juggle show: shows/lib/catching.rhai).
fn catch_tick() {
    import "lib/catching" as catching;
    catching::follow_and_grip(finger_lead_s);
}

// The fingers are closed by the predicted catch time at the latest.
fn on_catch_end() {
    fingers(1.0);
}

// To the throwing position: the torso straightens (the throw aims
// straight ahead), the animation takes the arm.
fn on_to_throw() {
    allow_twist(0.0);
    hand_rest();
}

// Throw at the guest's measured distance: slower for a nearer guest.
fn on_throw() {
    let d = guest_distance_m();
    let rate = if d.is_nan() { 1.0 } else { sqrt(d / throw_full_m) };
    rate = min(max(rate, throw_rate_min_frac), 1.0);
    play_at_rate("throw", rate);
    let to = if d.is_nan() { "a guest not yet seen" } else { `${fmt(d)} m` };
    log(`throwing back to ${to} at rate ${fmt(rate)}`);
}

// A miss: open the hand and turn the palm over, showing it empty (and
// letting go of a ball the camera did not see in it, which would otherwise
// hide the next throw from perception).
fn on_missed() {
    fingers(0.1);
    hand_rest();
    set_joint("l_forearm_roll", 1.3);
}

// Palm up again.
fn palm_up() {
    release_joint("l_forearm_roll");
}
