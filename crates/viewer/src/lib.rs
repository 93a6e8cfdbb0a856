//! `endonav serve`: a browser viewer of the navigation task. Watch a controller (the
//! scripted expert, the baselines, a checkpoint's policy) run live at real time or faster,
//! replay recorded episodes (demonstration sets, `eval --episodes-out` files) with
//! play/pause/step/scrub, and drive both devices by keyboard, recording each finished
//! episode in the demonstration format (`env::DemoWriter`), so `endonav demo stats` and
//! the IRL learner read it unchanged.
//!
//! # Model
//! One HTTP + WebSocket server ([`start`] → [`Server`]) serves an embedded page and, per
//! WebSocket connection, a *session*: a thread owning that page's episode (an
//! `env::Env` over the device mechanics, built by `env::evaluation::make_env`). Episodes
//! are the evaluation schedule's (`env::evaluation::scheduled_episode`): episode `k` of a
//! case watched here is the episode `endonav eval` runs as that case's episode `k`, with the
//! same controller seed, so it ends with the same metrics.
//!
//! # Units
//! As everywhere in endonav: mm, s, rad (degrees only where the page shows them, named
//! `_deg`), N (the page shows mN). Device shapes travel at 0.01 mm resolution.
//!
//! # Invariants
//! - The server listens on loopback unless [`ViewerConfig::allow_remote`] is set.
//! - It reads only inside [`ViewerConfig::runs_dir`] and [`ViewerConfig::record_dir`] on a
//!   client's request ([`files::resolve`]), and writes only inside the latter.
//! - A client message that is too large, too frequent or malformed gets an `error` frame;
//!   a simulator error or panic ends that episode; neither affects other connections.
//!
//! The protocol is in [`protocol`] and docs/viewer.md.
#![warn(missing_docs)]

mod assets;
mod config;
mod episode;
mod error;
pub mod files;
pub mod protocol;
mod replay;
mod scene;
mod server;
mod session;
mod shared;
pub mod teleop;

pub use config::{Limits, ViewerConfig, DEFAULT_PORT};
pub use error::{Result, ViewerError};
pub use scene::{render_scene, Scene, SCENE_WIDTH_PX};
pub use server::{start, Server};
pub use session::MAX_SPEED;
