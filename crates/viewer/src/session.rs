//! One page connection: a thread that owns its episode and answers the page's messages.
//!
//! Why a thread per connection: a control step is CPU work (milliseconds of solver), so it
//! runs outside the async reactor, and each connection's episode is its own (one page
//! stepping fast never delays another page's frames). The thread waits for either the
//! next message or the next step's time; it ends when the connection closes.

use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use env::{demo_step, Controller, DemoStep, DemoWriter, EpisodeLog};
use tokio::sync::mpsc::Sender;

use crate::episode::{self, outcome, Live};
use crate::error::Result;
use crate::protocol::{ClientMsg, EpisodePick, Frame, Outcome, ServerMsg};
use crate::replay;
use crate::shared::Shared;
use crate::teleop::{Teleop, DEFAULT_RAMP_S};

/// What the session sends to the connection's writer.
pub(crate) enum Out {
    /// A message (boxed: a `welcome` is hundreds of bytes, a frame's box 8).
    Msg(Box<ServerMsg>),
    /// A step (the writer batches consecutive frames).
    Frame(Box<Frame>),
}

/// Largest accepted playback speed, × real time.
pub const MAX_SPEED: f64 = 1000.0;

/// Who drives the running episode.
enum Driver {
    /// A scripted controller or a policy.
    Controller(Box<dyn Controller>),
    /// The keyboard; the episode's records so far.
    Keyboard {
        steps: Vec<DemoStep>,
        record: bool,
        keep_failures: bool,
    },
}

struct Running {
    live: Live,
    driver: Driver,
    label: String,
    next_step: Instant,
}

/// A keyboard demonstration set of this session (created on its first recording).
struct Recording {
    writer: DemoWriter,
    /// Its folder, relative to the record folder.
    name: String,
}

struct Session {
    shared: Arc<Shared>,
    out: Sender<Out>,
    id: u64,
    run: Option<Running>,
    paused: bool,
    /// × real time; `None` = as fast as possible.
    speed: Option<f64>,
    keys: Teleop,
    recording: Option<Recording>,
    scene_sent: Option<usize>,
    closed: bool,
}

/// Serve one connection until it closes: `rx` brings its parsed messages, `out` takes
/// what it sends.
pub(crate) fn run(shared: Arc<Shared>, rx: Receiver<ClientMsg>, out: Sender<Out>, id: u64) {
    let mut s = Session {
        shared,
        out,
        id,
        run: None,
        paused: false,
        speed: Some(1.0),
        keys: Teleop::new(DEFAULT_RAMP_S),
        recording: None,
        scene_sent: None,
        closed: false,
    };
    s.send(s.shared.welcome());
    s.send(ServerMsg::Listing(s.shared.listing()));
    let first = s.shared.config.initial_case;
    s.send_scene(first);
    while !s.closed {
        let wait = match &s.run {
            Some(r) if !s.paused => r.next_step.saturating_duration_since(Instant::now()),
            _ => Duration::from_secs(3600),
        };
        match rx.recv_timeout(wait) {
            Ok(msg) => s.handle(msg),
            Err(RecvTimeoutError::Timeout) => {
                if s.run.is_some() && !s.paused {
                    s.step();
                    let interval = s.interval();
                    if let Some(r) = &mut s.run {
                        let now = Instant::now();
                        r.next_step = (r.next_step + interval).max(now);
                    }
                }
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
}

impl Session {
    fn send(&mut self, m: ServerMsg) {
        if self.out.blocking_send(Out::Msg(Box::new(m))).is_err() {
            self.closed = true;
        }
    }

    fn send_frame(&mut self, f: Frame) {
        if self.out.blocking_send(Out::Frame(Box::new(f))).is_err() {
            self.closed = true;
        }
    }

    fn fail(&mut self, code: &'static str, e: impl std::fmt::Display) {
        self.send(ServerMsg::error(code, e.to_string()));
    }

    fn send_scene(&mut self, case: usize) {
        if self.scene_sent == Some(case) {
            return;
        }
        match self.shared.scene(case) {
            Ok(s) => {
                self.scene_sent = Some(case);
                self.send(ServerMsg::Scene(s.info.clone()));
            }
            Err(e) => self.fail("bad_request", e),
        }
    }

    /// Time between steps at the current speed (tele-operation is always real time).
    fn interval(&self) -> Duration {
        let dt = self.shared.task.dt_s();
        match &self.run {
            Some(Running {
                driver: Driver::Keyboard { .. },
                ..
            }) => Duration::from_secs_f64(dt),
            _ => match self.speed {
                Some(f) => Duration::from_secs_f64(dt / f),
                None => Duration::ZERO,
            },
        }
    }

    fn status(&mut self) {
        let (paused, speed) = (self.paused, self.speed);
        self.send(ServerMsg::Status { paused, speed });
    }

    fn handle(&mut self, msg: ClientMsg) {
        match msg {
            ClientMsg::Watch {
                pick,
                controller,
                checkpoint,
                speed,
            } => {
                if let Err(e) = check_speed(speed) {
                    return self.fail("bad_request", e);
                }
                self.speed = speed;
                if let Err(e) = self.start_watch(&pick, &controller, checkpoint.as_deref()) {
                    self.fail("bad_request", e);
                }
            }
            ClientMsg::Teleop {
                pick,
                keep_failures,
                record,
            } => {
                if let Err(e) = self.start_teleop(&pick, record, keep_failures) {
                    self.fail("bad_request", e);
                }
            }
            ClientMsg::Replay {
                root,
                path,
                episode,
                checkpoint,
            } => {
                self.stop("stopped for a replay");
                match replay::load(&self.shared, root, &path, episode, checkpoint.as_deref()) {
                    Ok((case, msg)) => {
                        self.send_scene(case);
                        self.send(msg);
                    }
                    Err(e) => self.fail("bad_request", e),
                }
            }
            ClientMsg::Pause { paused } => {
                self.paused = paused;
                if let Some(r) = &mut self.run {
                    r.next_step = Instant::now();
                }
                self.status();
            }
            ClientMsg::Step => {
                if self.run.is_none() {
                    self.fail("bad_request", "no episode is running");
                } else if !self.paused {
                    self.fail("bad_request", "`step` steps a paused episode: pause first");
                } else {
                    self.step();
                }
            }
            ClientMsg::Speed { factor } => match check_speed(factor) {
                Ok(()) => {
                    self.speed = factor;
                    self.status();
                }
                Err(e) => self.fail("bad_request", e),
            },
            ClientMsg::Keys { held } => {
                if held.len() > 8 {
                    return self.fail("bad_request", "at most 8 keys can be held");
                }
                self.keys.set_held(&held);
            }
            ClientMsg::Stop => self.stop("stopped"),
            ClientMsg::List => {
                let l = self.shared.listing();
                self.send(ServerMsg::Listing(l));
            }
        }
    }

    fn begin(&mut self, live: Live, driver: Driver, label: String, mode: &'static str) {
        self.stop("stopped for a new episode");
        let case = live.reset.spec.case_index;
        self.send_scene(case);
        let t = live.reset.target_mm;
        let speed = match driver {
            Driver::Keyboard { .. } => Some(1.0),
            Driver::Controller(_) => self.speed,
        };
        self.send(ServerMsg::Episode {
            mode,
            controller: label.clone(),
            case,
            case_key: live.reset.case_key.clone(),
            spec: live.reset.spec,
            episode: live.episode,
            seed: live.seed,
            target_mm: [t.x, t.y, t.z],
            initial_path_length_mm: live.reset.initial_path_length_mm,
            speed,
            paused: self.paused,
        });
        self.send_frame(live.frame(None, None));
        self.keys.release_all();
        self.run = Some(Running {
            live,
            driver,
            label,
            next_step: Instant::now() + self.interval(),
        });
        // The interval depends on the driver: recompute it now that it is known.
        let iv = self.interval();
        if let Some(r) = &mut self.run {
            r.next_step = Instant::now() + iv;
        }
    }

    fn start_watch(
        &mut self,
        pick: &EpisodePick,
        name: &str,
        checkpoint: Option<&str>,
    ) -> Result<()> {
        let (mut c, label, params) = episode::controller(&self.shared, name, checkpoint)?;
        let params = params.unwrap_or_else(|| self.shared.task.clone());
        let live = episode::start(&params, &self.shared.cases, pick)?;
        episode::reset_controller(c.as_mut(), live.seed);
        self.begin(live, Driver::Controller(c), label, "watch");
        Ok(())
    }

    fn start_teleop(
        &mut self,
        pick: &EpisodePick,
        record: bool,
        keep_failures: bool,
    ) -> Result<()> {
        let live = episode::start(&self.shared.task, &self.shared.cases, pick)?;
        let first = demo_step(&live.env, None, None)?;
        self.begin(
            live,
            Driver::Keyboard {
                steps: vec![first],
                record,
                keep_failures,
            },
            "keyboard".into(),
            "teleop",
        );
        Ok(())
    }

    /// End the running episode early (never recorded).
    fn stop(&mut self, why: &str) {
        if self.run.take().is_some() {
            self.send(ServerMsg::End {
                outcome: Outcome {
                    success: false,
                    reason: why.into(),
                    metrics: None,
                },
                recorded: None,
                note: Some("ended early: not recorded".into()),
            });
        }
    }

    fn step(&mut self) {
        let Some(mut r) = self.run.take() else { return };
        let dt = r.live.env.params().dt_s();
        let result = match &mut r.driver {
            Driver::Controller(c) => r.live.step(Some(c.as_mut()), None),
            Driver::Keyboard { .. } => {
                let a = self.keys.step(dt);
                r.live.step(None, Some(a))
            }
        };
        let (action, out) = match result {
            Ok(x) => x,
            Err(e) => {
                // The episode is over; the environment goes with it.
                self.fail("sim_error", &e);
                self.send(ServerMsg::End {
                    outcome: Outcome {
                        success: false,
                        reason: format!("error: {e}"),
                        metrics: None,
                    },
                    recorded: None,
                    note: Some("the episode failed: not recorded".into()),
                });
                return;
            }
        };
        if let Driver::Keyboard { steps, .. } = &mut r.driver {
            match demo_step(&r.live.env, Some(action), Some(&out)) {
                Ok(s) => steps.push(s),
                Err(e) => return self.fail("sim_error", e),
            }
        }
        self.send_frame(r.live.frame(Some(action), Some(&out)));
        if !out.done() {
            self.run = Some(r);
            return;
        }
        let Some(metrics) = r.live.env.episode_metrics().cloned() else {
            return self.fail("sim_error", "a finished episode without metrics");
        };
        let oc = outcome(&metrics, out.info.sim_error.as_deref());
        let (recorded, note) = match r.driver {
            Driver::Keyboard {
                steps,
                record,
                keep_failures,
            } => {
                if !record {
                    (None, Some("recording is off".to_string()))
                } else if !(metrics.success || keep_failures) {
                    (
                        None,
                        Some("failed episode not recorded (tick “keep failed episodes”)".into()),
                    )
                } else {
                    let log = EpisodeLog {
                        reset: r.live.reset.clone(),
                        steps,
                        metrics: metrics.clone(),
                        controller: r.label.clone(),
                    };
                    match self.record(&log) {
                        Ok(path) => (Some(path), None),
                        Err(e) => {
                            self.fail("io", &e);
                            (None, Some(format!("recording failed: {e}")))
                        }
                    }
                }
            }
            Driver::Controller(_) => (None, None),
        };
        self.send(ServerMsg::End {
            outcome: oc,
            recorded,
            note,
        });
    }

    /// Append an episode to this session's demonstration set; its path relative to the
    /// record folder.
    fn record(&mut self, log: &EpisodeLog) -> Result<String> {
        if self.recording.is_none() {
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let name = format!("keyboard-{secs}-{}-{}", std::process::id(), self.id);
            let dir = self.shared.config.record_dir.join(&name);
            let writer = DemoWriter::create(&dir, &self.shared.task)?;
            self.recording = Some(Recording { writer, name });
        }
        let rec = self.recording.as_mut().expect("created above");
        rec.writer.write_episode(log.meta(), &log.steps)?;
        let file = rec
            .writer
            .manifest()
            .episodes
            .last()
            .map(|e| e.file.clone())
            .unwrap_or_default();
        Ok(format!("{}/{file}", rec.name))
    }
}

fn check_speed(s: Option<f64>) -> Result<(), String> {
    match s {
        None => Ok(()),
        Some(f) if f.is_finite() && f > 0.0 && f <= MAX_SPEED => Ok(()),
        Some(f) => Err(format!(
            "speed {f} is outside (0, {MAX_SPEED}] × real time (null: as fast as possible)"
        )),
    }
}
