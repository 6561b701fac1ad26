//! Integration tests, one module per area, sharing `util`.

mod util;

mod architecture;
mod cameras;
mod cli;
mod corpus;
mod determinism;
mod dmx;
mod docs;
mod envelope;
mod estop;
mod experiments;
mod flight;
mod fuzz;
mod held_ball;
mod ik;
mod messages;
mod oni;
mod perception;
mod poses;
mod prediction;
mod record;
mod ros2;
mod safety;
mod scenes;
mod show_format;
mod shows;
mod vars;
mod view;
