//! The simulated world: balls, the thrower, the guest and the hydraulic figure.
//!
//! [`World::step`] advances everything by one 1 ms step: the valve loops,
//! the hand's kinematics, the thrower's swing, every ball's flight, its
//! contact with the hand and the floor, and the guest's catch. Joint
//! setpoints come in through [`World::command`] at the control rate;
//! [`World::snapshot`] gives the ground truth a camera would see (with the
//! people walking through the room of [`WorldConfig::scene`]), and
//! [`World::drain_events`] what happened (releases, catches, landings).
//!
//! Time is an integer count of nanoseconds, so the same seed gives the same
//! run on every machine.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::figure::{Figure, HandPose, Pose};

use super::ball::{self, BallParams, BallState};
use super::conditions::Conditions;
use super::guest::Guest;
use super::hand::{self, ContactEvent, Grip, HandKinematics};
use super::hydraulics::ServoBank;
use super::scenes::{Scene, SceneName};
use super::thrower::{AimArea, Profile, ThrowPlan, Thrower};

/// The physics step: 1 ms (1 kHz), the valve loops' rate.
pub const STEP_NS: u64 = 1_000_000;

/// How the world is set up.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    pub seed: u64,
    pub profile: Profile,
    /// Seconds between releases.
    pub throw_interval_s: f64,
    /// The first release.
    pub first_throw_s: f64,
    /// Stop throwing after this many (None: never stop).
    pub max_throws: Option<usize>,
    pub ball: BallParams,
    /// Height of the catching plane, for the crossing events.
    pub plane_z_m: f64,
    /// A ball of this colour fixed to the open palm (the calibration rig,
    /// paper II-E-1).
    pub ball_on_palm: Option<String>,
    /// How far in front of the figure the guest sits (the paper: 2.5 m).
    pub guest_distance_m: f64,
    /// Where expert throwers aim: the figure's catching region, which they
    /// have learnt by playing (None: around the hand's ready position).
    pub expert_area: Option<AimArea>,
    /// Spin, the measuring frame's tilt, blur, the thrower's shirt.
    pub conditions: Conditions,
    /// The room the camera films (`sim/scenes.rs`; the studio by default).
    pub scene: SceneName,
}

impl WorldConfig {
    /// The same world under `conditions`: gravity in the measuring frame
    /// leans by their tilt, and the thrower's balls spin.
    pub fn with_conditions(mut self, conditions: Conditions) -> WorldConfig {
        self.ball.gravity_mps2 = conditions.gravity_mps2(self.seed);
        self.conditions = conditions;
        self
    }

    /// The paper's setup for a figure: thrower 2.5 m away, one throw every
    /// 5 s (a juggler every 2 s), the figure's catching plane.
    pub fn new(figure: &Figure, seed: u64, profile: Profile) -> WorldConfig {
        WorldConfig {
            seed,
            profile,
            throw_interval_s: if profile == Profile::Juggler {
                2.0
            } else {
                5.0
            },
            first_throw_s: 1.0,
            max_throws: None,
            ball: BallParams::default(),
            plane_z_m: figure.catch_plane_z_m,
            ball_on_palm: None,
            guest_distance_m: 2.5,
            expert_area: None,
            conditions: Conditions::kind(),
            scene: SceneName::Studio,
        }
    }
}

/// What a ball is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum BallPhase {
    /// In the guest's hand, swinging toward the release.
    Swing(Box<ThrowPlan>),
    /// Flying (or rolling) freely.
    Free { ignore_hand_until_ns: u64 },
    /// In the figure's hand.
    InHand(Grip),
    /// Fixed to the palm's centre whatever the fingers do (calibration).
    Attached,
    /// Caught by the guest: out of play.
    WithGuest,
}

/// One ball in the world.
#[derive(Debug, Clone)]
pub struct Ball {
    pub id: usize,
    pub color: String,
    pub state: BallState,
    pub phase: BallPhase,
    /// The throw that brought it in, if it came from the thrower.
    pub throw_index: Option<usize>,
    /// Thrown by the figure (the guest may catch it).
    pub from_figure: bool,
    /// This ball's flight parameters (drag differs from ball to ball).
    pub params: BallParams,
    crossed_plane: bool,
    landed: bool,
    resting_since_ns: Option<u64>,
}

/// Something that happened, stamped with the world time.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldEvent {
    Released {
        ball: usize,
        t_s: f64,
        plan: Box<ThrowPlan>,
    },
    CrossedPlane {
        ball: usize,
        t_s: f64,
        pos_m: Vector3<f64>,
    },
    Landed {
        ball: usize,
        t_s: f64,
        pos_m: Vector3<f64>,
    },
    Hand {
        ball: usize,
        t_s: f64,
        event: ContactEvent,
    },
    GuestCaught {
        ball: usize,
        t_s: f64,
        /// The ball's speed as it reached the guest's hands.
        speed_mps: f64,
    },
    /// A ball left the figure's palm with the hand's velocity (a throw).
    ThrownBack {
        ball: usize,
        t_s: f64,
        pos_m: Vector3<f64>,
        vel_mps: Vector3<f64>,
    },
}

/// The ground truth of one ball.
#[derive(Debug, Clone, PartialEq)]
pub struct BallTruth {
    pub id: usize,
    pub color: String,
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    pub in_figure_hand: bool,
    pub in_guest_hand: bool,
}

/// The ground truth of a person walking through the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonTruth {
    /// What they are called in reports ("walker in red").
    pub name: String,
    /// Which of the scene's walkers (`Scene::walkers`) this is.
    pub walker: usize,
    /// The centre of their head (the seated guest's is `guest_head_m`).
    pub head_m: Vector3<f64>,
    /// Their walking velocity (horizontal).
    pub vel_mps: Vector3<f64>,
    /// Their gait's phase: a full cycle (two steps) is 2 pi.
    pub stride_rad: f64,
}

/// The ground truth at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSnapshot {
    pub t_ns: u64,
    pub balls: Vec<BallTruth>,
    pub hand: HandPose,
    pub hand_vel_mps: Vector3<f64>,
    pub finger_closure: f64,
    pub joints: Pose,
    pub guest_head_m: Vector3<f64>,
    /// The people walking through the room now (none in the studio).
    pub people: Vec<PersonTruth>,
}

/// The whole simulated world.
#[derive(Debug, Clone)]
pub struct World {
    figure: Arc<Figure>,
    config: WorldConfig,
    t_ns: u64,
    servo: ServoBank,
    kin: HandKinematics,
    guest: Guest,
    scene: Arc<Scene>,
    thrower: Thrower,
    balls: Vec<Ball>,
    next_ball_id: usize,
    next_release_s: f64,
    throws_started: usize,
    events: Vec<WorldEvent>,
}

impl World {
    /// A world with the figure at rest and the first throw to come.
    pub fn new(figure: Arc<Figure>, config: WorldConfig) -> World {
        let start = figure.rest_pose();
        let servo = ServoBank::new(&figure, &start);
        let guest = Guest::new(config.seed, config.guest_distance_m);
        let scene = Arc::new(Scene::build(config.scene, config.seed));
        let aim = aim_point(&figure, config.plane_z_m);
        let mut thrower = Thrower::new(config.profile, aim, config.seed);
        thrower.expert_area = config.expert_area.clone();
        thrower.conditions = config.conditions.clone();
        let kin = HandKinematics {
            pose: figure.left_arm.forward(&start),
            vel_mps: Vector3::zeros(),
            accel_mps2: Vector3::zeros(),
            closure: finger_closure(&figure, &start),
        };
        let mut balls = Vec::new();
        if let Some(color) = &config.ball_on_palm {
            let centre = hand::PalmOffset {
                width_m: 0.0,
                length_m: 0.0,
            };
            balls.push(Ball {
                id: 0,
                color: color.clone(),
                state: BallState {
                    pos_m: hand::ball_in_hand(&kin, &centre, config.ball.radius_m()),
                    vel_mps: Vector3::zeros(),
                },
                phase: BallPhase::Attached,
                throw_index: None,
                from_figure: false,
                params: config.ball,
                crossed_plane: false,
                landed: false,
                resting_since_ns: None,
            });
        }
        World {
            next_release_s: config.first_throw_s,
            figure,
            config,
            t_ns: 0,
            servo,
            kin,
            guest,
            scene,
            thrower,
            next_ball_id: balls.len(),
            balls,
            throws_started: 0,
            events: Vec::new(),
        }
    }

    pub fn t_ns(&self) -> u64 {
        self.t_ns
    }

    pub fn t_s(&self) -> f64 {
        self.t_ns as f64 * 1e-9
    }

    pub fn figure(&self) -> &Arc<Figure> {
        &self.figure
    }

    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    pub fn guest(&self) -> &Guest {
        &self.guest
    }

    /// The room and who walks through it.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// Throws started so far.
    pub fn throws_started(&self) -> usize {
        self.throws_started
    }

    /// True when every planned throw has been made and no ball is in play.
    pub fn finished(&self) -> bool {
        self.config
            .max_throws
            .is_some_and(|n| self.throws_started >= n)
            && self.balls.iter().all(|b| {
                b.resting_since_ns.is_some()
                    || matches!(
                        b.phase,
                        BallPhase::WithGuest | BallPhase::Attached | BallPhase::InHand(_)
                    )
            })
    }

    /// New joint setpoints for the valve loops (at the control rate).
    pub fn command(&mut self, setpoint: &Pose) {
        self.servo.command(setpoint);
    }

    /// Steps until the world time reaches `t_ns`.
    pub fn advance_to(&mut self, t_ns: u64) {
        while self.t_ns < t_ns {
            self.step();
        }
    }

    /// One 1 ms step of everything.
    pub fn step(&mut self) {
        let dt_s = STEP_NS as f64 * 1e-9;
        self.servo.step(dt_s);
        self.t_ns += STEP_NS;
        let t_s = self.t_s();

        let joints = self.servo.positions();
        let qdot = self.servo.velocities();
        let vel = self.figure.left_arm.palm_velocity(&joints, &qdot);
        self.kin = HandKinematics {
            pose: self.figure.left_arm.forward(&joints),
            accel_mps2: (vel - self.kin.vel_mps) / dt_s,
            vel_mps: vel,
            closure: finger_closure(&self.figure, &joints),
        };

        self.start_throws(t_s);
        let radius_m = self.config.ball.radius_m();
        let gravity = self.config.ball.gravity_mps2;
        // One ball fits in the palm: another lying there is in the way.
        let mut occupied = self
            .balls
            .iter()
            .any(|b| matches!(b.phase, BallPhase::InHand(_) | BallPhase::Attached));
        for b in &mut self.balls {
            match &b.phase {
                BallPhase::WithGuest => continue,
                BallPhase::Attached => {
                    let centre = hand::PalmOffset {
                        width_m: 0.0,
                        length_m: 0.0,
                    };
                    b.state.pos_m = hand::ball_in_hand(&self.kin, &centre, radius_m);
                    b.state.vel_mps = self.kin.vel_mps;
                    continue;
                }
                BallPhase::Swing(plan) => {
                    if t_s >= plan.t_release_s {
                        b.state = plan.swing_state(plan.t_release_s);
                        self.events.push(WorldEvent::Released {
                            ball: b.id,
                            t_s,
                            plan: plan.clone(),
                        });
                        b.phase = BallPhase::Free {
                            ignore_hand_until_ns: 0,
                        };
                    } else {
                        b.state = plan.swing_state(t_s);
                    }
                    continue;
                }
                BallPhase::InHand(grip) => {
                    let (next, event) = hand::step_in_hand(
                        &self.figure.hand,
                        &self.kin,
                        *grip,
                        &mut b.state,
                        radius_m,
                        &gravity,
                        dt_s,
                    );
                    if let Some(event) = event {
                        self.events.push(WorldEvent::Hand {
                            ball: b.id,
                            t_s,
                            event,
                        });
                    }
                    b.phase = match next {
                        Some(g) => BallPhase::InHand(g),
                        // Just above the palm: it may land again at once.
                        None if event == Some(ContactEvent::Lifted) => BallPhase::Free {
                            ignore_hand_until_ns: 0,
                        },
                        None => {
                            if event != Some(ContactEvent::PoppedOut) {
                                self.events.push(WorldEvent::ThrownBack {
                                    ball: b.id,
                                    t_s,
                                    pos_m: b.state.pos_m,
                                    vel_mps: b.state.vel_mps,
                                });
                                b.from_figure = true;
                            }
                            BallPhase::Free {
                                ignore_hand_until_ns: self.t_ns + 150 * STEP_NS,
                            }
                        }
                    };
                    continue;
                }
                BallPhase::Free { .. } => {}
            }
            let BallPhase::Free {
                ignore_hand_until_ns,
            } = b.phase
            else {
                unreachable!("handled above")
            };
            let before = b.state;
            b.state = ball::rk4_step(&b.params, &b.state, dt_s);
            if !b.crossed_plane
                && before.pos_m.z >= self.config.plane_z_m
                && b.state.pos_m.z < self.config.plane_z_m
                && !b.from_figure
            {
                b.crossed_plane = true;
                let f =
                    (before.pos_m.z - self.config.plane_z_m) / (before.pos_m.z - b.state.pos_m.z);
                self.events.push(WorldEvent::CrossedPlane {
                    ball: b.id,
                    t_s: t_s - dt_s * (1.0 - f),
                    pos_m: before.pos_m + (b.state.pos_m - before.pos_m) * f,
                });
            }
            if ball::floor_contact(&b.params, &mut b.state) && !b.landed {
                b.landed = true;
                self.events.push(WorldEvent::Landed {
                    ball: b.id,
                    t_s,
                    pos_m: b.state.pos_m,
                });
            }
            if b.landed && b.state.vel_mps.norm() < 0.05 {
                b.resting_since_ns.get_or_insert(self.t_ns);
            }
            if self.t_ns >= ignore_hand_until_ns
                && let Some((event, grip)) = hand::free_ball_contact(
                    &self.figure.hand,
                    &self.kin,
                    &mut b.state,
                    radius_m,
                    occupied,
                )
            {
                self.events.push(WorldEvent::Hand {
                    ball: b.id,
                    t_s,
                    event,
                });
                if let Some(g) = grip {
                    b.phase = BallPhase::InHand(g);
                    occupied = true;
                }
                continue;
            }
            if b.from_figure && !b.landed && self.guest.can_catch(t_s, &b.state.pos_m) {
                b.phase = BallPhase::WithGuest;
                self.events.push(WorldEvent::GuestCaught {
                    ball: b.id,
                    t_s,
                    speed_mps: b.state.vel_mps.norm(),
                });
            }
        }
        // Balls that have lain on the floor for 2 s are picked up.
        let now = self.t_ns;
        self.balls.retain(|b| {
            b.phase != BallPhase::WithGuest
                && b.resting_since_ns.is_none_or(|t0| now - t0 < 2_000_000_000)
        });
    }

    fn start_throws(&mut self, t_s: f64) {
        let limit_reached = self
            .config
            .max_throws
            .is_some_and(|n| self.throws_started >= n);
        if limit_reached || t_s < self.next_release_s - super::thrower::SWING_S {
            return;
        }
        let release_s = self.next_release_s;
        let plan = self.thrower.plan(
            &self.config.ball,
            release_s,
            self.guest.release_point_m(release_s),
        );
        let id = self.next_ball_id;
        self.next_ball_id += 1;
        self.balls.push(Ball {
            id,
            color: plan.color.clone(),
            state: plan.swing_state(t_s),
            throw_index: Some(plan.index),
            params: plan.ball,
            phase: BallPhase::Swing(Box::new(plan)),
            from_figure: false,
            crossed_plane: false,
            landed: false,
            resting_since_ns: None,
        });
        self.throws_started += 1;
        self.next_release_s += self.config.throw_interval_s;
    }

    /// Everything that happened since the last call.
    pub fn drain_events(&mut self) -> Vec<WorldEvent> {
        std::mem::take(&mut self.events)
    }

    /// The ground truth now.
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            t_ns: self.t_ns,
            balls: self
                .balls
                .iter()
                .map(|b| BallTruth {
                    id: b.id,
                    color: b.color.clone(),
                    pos_m: b.state.pos_m,
                    vel_mps: b.state.vel_mps,
                    in_figure_hand: matches!(b.phase, BallPhase::InHand(_) | BallPhase::Attached),
                    in_guest_hand: matches!(b.phase, BallPhase::Swing(_)),
                })
                .collect(),
            hand: self.kin.pose,
            hand_vel_mps: self.kin.vel_mps,
            finger_closure: self.kin.closure,
            joints: self.servo.positions(),
            guest_head_m: self.guest.head_m(self.t_s()),
            people: self.scene.people_at(self.t_s()),
        }
    }

    /// The balls in play.
    pub fn balls(&self) -> &[Ball] {
        &self.balls
    }
}

/// Mean finger curl as a fraction of each finger's travel.
pub fn finger_closure(figure: &Figure, pose: &Pose) -> f64 {
    let fingers = &figure.hand.fingers;
    let sum: f64 = fingers
        .iter()
        .map(|&f| {
            let j = figure.joint(f);
            (pose.get(f) - j.min_rad) / (j.max_rad - j.min_rad)
        })
        .sum();
    sum / fingers.len() as f64
}

/// Where the thrower aims: the figure's palm in its `ready` pose (or at rest
/// if it has none), on the catching plane.
pub fn aim_point(figure: &Figure, plane_z_m: f64) -> Vector3<f64> {
    let pose = figure
        .pose("ready")
        .cloned()
        .unwrap_or_else(|| figure.rest_pose());
    let palm = figure.left_arm.forward(&pose).position_m;
    Vector3::new(palm.x, palm.y, plane_z_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky() -> Arc<Figure> {
        crate::figure::test_figure()
    }

    #[test]
    fn a_ball_thrown_at_a_still_ready_hand_with_closing_fingers_is_held() {
        let figure = sky();
        let mut config = WorldConfig::new(&figure, 3, Profile::Juggler);
        config.max_throws = Some(1);
        let mut world = World::new(figure.clone(), config);
        let mut ready = figure.pose("ready").unwrap().clone();
        world.command(&ready);
        // Close the fingers shortly before the planned arrival, as the
        // paper's figure does at the predicted catch time.
        let mut close_at_s = f64::INFINITY;
        let mut caught = false;
        let mut t = world.t_ns();
        while t < 4_000_000_000 {
            t += 33_333_333;
            world.advance_to(t);
            for e in world.drain_events() {
                match e {
                    WorldEvent::Released { plan, .. } => {
                        close_at_s = plan.t_release_s + plan.intended_flight_s - 0.2;
                    }
                    WorldEvent::Hand {
                        event: ContactEvent::Gripped,
                        ..
                    } => caught = true,
                    _ => {}
                }
            }
            if world.t_s() >= close_at_s {
                for &f in &figure.hand.fingers {
                    ready.set(f, 1.4);
                }
            }
            world.command(&ready);
        }
        // A juggler's 5 cm scatter lands on a 13 cm palm most of the time;
        // this seed's throw does.
        assert!(caught);
        let snap = world.snapshot();
        assert!(snap.balls.iter().any(|b| b.in_figure_hand));
    }

    #[test]
    fn without_a_hand_in_the_way_balls_land_beyond_the_figure() {
        let figure = sky();
        let mut config = WorldConfig::new(&figure, 5, Profile::Novice);
        config.max_throws = Some(3);
        let mut world = World::new(figure, config);
        let mut landed = 0;
        while world.t_ns() < 20_000_000_000 && !world.finished() {
            world.step();
            for e in world.drain_events() {
                if let WorldEvent::Landed { pos_m, .. } = e {
                    assert!(pos_m.x < 0.6, "{pos_m:?}");
                    landed += 1;
                }
            }
        }
        assert_eq!(landed, 3);
    }
}
