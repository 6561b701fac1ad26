// Shared by the catch and juggle shows: a module imported where it is used
// (`import "lib/catching" as catching;` inside the function). A module's
// functions see the API but not the show's parameters: pass them in.

// While the predicted catch point is reachable, move the hand there (the
// prediction itself stops changing 66 ms before the catch). Close the
// fingers `lead_s` before the predicted catch time.
fn follow_and_grip(lead_s) {
    if has_catch() && catch_reachable() {
        hand_to_catch();
    }
    if has_catch() && time_to_catch_s() < lead_s {
        fingers(1.0);
    }
}
