//! The GA worker thread and its message protocol.
//!
//! [`Worker::start`] spawns a thread named `ga-worker` that runs [`run::classify`], the entry
//! point the command line uses too, and turns its reports into [`Event`]s on a bounded channel,
//! calling a waker after each so a UI can repaint.
//! The receiver is polled with `try_recv`; nothing here ever waits on it except for back-pressure
//! on a full channel, which only slows the worker.
//!
//! Delivery rules:
//! - Generation reports are never dropped but may be **coalesced**: when the channel is full they
//!   wait in the worker and go out together in one [`Event::Generations`].
//! - A new best classification ([`Event::Best`]), a finished K, the end and a failure are always
//!   delivered (the worker waits for room), after every generation report before them.
//!
//! Control: [`Command`]s pause, resume and stop between generations (the worker answers
//! `classify`'s callback with them, and holds inside it while paused); dropping the [`Worker`]
//! sets its cancel flag (as puffin's `Client` does) and the thread ends at the next generation.
//! Only immutable `Arc`s cross the thread boundary.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::analysis::sweep::SweepPoint;
use crate::motion::Motion;
use crate::report::Classification;
pub use crate::run::Progress;
use crate::run::{self, Capture, Control, Ready, Report, RunSettings};

/// Something that wakes the receiving side (a UI's `request_repaint`).
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// Events can queue up to this many before generation reports start to coalesce.
pub const CHANNEL_CAPACITY: usize = 64;

/// What the UI tells the worker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Hold between generations.
    Pause,
    /// Carry on after [`Command::Pause`].
    Resume,
    /// Finish now: the result so far is reported as [`Event::Finished`] with `stopped` set.
    Stop,
}

/// What the worker reports.
#[derive(Clone, Debug)]
pub enum Event {
    /// Preparing the capture: the fraction done (0 to 1).
    Preparing(f64),
    /// The capture is ready and the search starts.
    Prepared(Ready),
    /// Generation reports, oldest first; more than one when they were coalesced.
    Generations(Vec<Progress>),
    /// A better classification at the K running now.
    Best(Arc<Classification>),
    /// A K finished: its point of the score-against-K curve and its best classification.
    KFinished(SweepPoint, Arc<Classification>),
    /// The search ended.
    Finished {
        /// The chosen classification, with the whole sweep curve; `None` if stopped before any
        /// generation ran.
        result: Option<Arc<Classification>>,
        /// Whether the user stopped it.
        stopped: bool,
        /// Seconds the search took.
        secs: f64,
    },
    /// Preparing or running failed; the message says why.
    Failed(String),
}

/// What a run needs.
#[derive(Clone)]
pub struct Job {
    /// The capture.
    pub motion: Arc<Motion>,
    /// Where it came from, for the result's `capture.path`.
    pub path: PathBuf,
    /// The run's settings.
    pub settings: RunSettings,
}

/// A running worker. Dropping it stops the thread at its next generation.
pub struct Worker {
    commands: Sender<Command>,
    events: Receiver<Event>,
    cancel: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts the `ga-worker` thread on `job`; `wake` is called after every event sent.
    pub fn start(job: Job, wake: Waker) -> std::io::Result<Self> {
        let (commands, command_rx) = mpsc::channel();
        let (event_tx, events) = mpsc::sync_channel(CHANNEL_CAPACITY);
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        let thread = std::thread::Builder::new()
            .name("ga-worker".into())
            .spawn(move || {
                let mut out = Outbox {
                    tx: event_tx,
                    pending: Vec::new(),
                    wake,
                };
                // The search runs in a pool one thread smaller than the machine, so the UI
                // thread always has a core of its own.
                let threads = std::thread::available_parallelism()
                    .map_or(1, |n| n.get().saturating_sub(1).max(1));
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("ga-worker-{i}"))
                    .build();
                let tx = out.tx.clone();
                let wake = out.wake.clone();
                let path = job.path.clone();
                // A panic in the search must not leave the UI waiting: it becomes a failure.
                let outcome =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || match pool {
                        Ok(pool) => pool.install(move || run(&job, command_rx, &flag, &mut out)),
                        Err(_) => run(&job, command_rx, &flag, &mut out),
                    }));
                if let Err(panic) = outcome {
                    let what = panic
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "unknown cause".into());
                    let _ = tx.send(Event::Failed(format!(
                        "{}: the search stopped on an internal error ({what}); please report it",
                        path.display()
                    )));
                    wake();
                }
            })?;
        Ok(Self {
            commands,
            events,
            cancel,
            thread: Some(thread),
        })
    }

    /// Sends a command; ignored once the worker has ended.
    pub fn send(&self, command: Command) {
        let _ = self.commands.send(command);
    }

    /// The next event, if one is waiting. Never blocks.
    pub fn try_recv(&self) -> Option<Event> {
        self.events.try_recv().ok()
    }

    /// Waits up to `timeout` for the next event (for tests and the command line; a UI polls
    /// [`Worker::try_recv`]).
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Event> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Whether the thread has ended.
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
        // The thread is not joined: it may be deep in a table build, and the UI must not wait.
        // It sees the flag at its next generation, and its sends fail once `events` is gone.
        drop(self.thread.take());
    }
}

/// The worker's side of the event channel.
struct Outbox {
    tx: SyncSender<Event>,
    pending: Vec<Progress>,
    wake: Waker,
}

impl Outbox {
    /// Queues a generation report, sending it (with any held back) if there is room.
    fn generation(&mut self, p: Progress) -> Result<(), Gone> {
        self.pending.push(p);
        let batch = std::mem::take(&mut self.pending);
        match self.tx.try_send(Event::Generations(batch)) {
            Ok(()) => {
                (self.wake)();
                Ok(())
            }
            Err(TrySendError::Full(Event::Generations(batch))) => {
                self.pending = batch;
                Ok(())
            }
            Err(TrySendError::Full(_)) => Ok(()),
            Err(TrySendError::Disconnected(_)) => Err(Gone),
        }
    }

    /// Sends an event that must arrive, after every report held back; waits for room.
    fn must(&mut self, event: Event) -> Result<(), Gone> {
        if !self.pending.is_empty() {
            let batch = std::mem::take(&mut self.pending);
            self.tx.send(Event::Generations(batch)).map_err(|_| Gone)?;
        }
        self.tx.send(event).map_err(|_| Gone)?;
        (self.wake)();
        Ok(())
    }
}

/// The receiver has gone: the worker can stop.
struct Gone;

/// Runs the job through [`run::classify`], turning its reports into events and the UI's commands
/// into its answers: a paused worker waits inside the callback, and only there.
fn run(job: &Job, commands: Receiver<Command>, cancel: &AtomicBool, out: &mut Outbox) {
    let captures = [Capture {
        path: job.path.clone(),
        motion: job.motion.clone(),
    }];
    // The callback may be called from the thread building the table, so it must be `Send`;
    // the command receiver is not `Sync`, so it is reached through a lock.
    let commands = Mutex::new(commands);
    let mut paused = false;
    let mut gone = false;
    let mut on_report = |report: Report| -> Control {
        let sent = match report {
            Report::Preparing(f) => {
                // A full channel only means the UI has not caught up: skip this one.
                if out.tx.try_send(Event::Preparing(f)).is_ok() {
                    (out.wake)();
                }
                // Commands wait until the search starts, as the table cannot stop midway.
                return if cancel.load(Ordering::Relaxed) {
                    Control::Stop
                } else {
                    Control::Continue
                };
            }
            Report::Prepared(ready) => out.must(Event::Prepared(ready)),
            Report::Generation(p) => out.generation(p),
            Report::Best(c) => out.must(Event::Best(c)),
            Report::KFinished(point, c) => out.must(Event::KFinished(point, c)),
        };
        if sent.is_err() {
            gone = true;
            return Control::Stop;
        }
        match commands.lock() {
            Ok(commands) => obey(&commands, cancel, &mut paused, &mut gone),
            Err(_) => Control::Stop,
        }
    };
    let outcome = run::classify(&captures, &job.settings, &mut on_report);
    if gone {
        return;
    }
    let _ = match outcome {
        Ok(outcome) => out.must(Event::Finished {
            result: outcome.classification.map(Arc::new),
            stopped: outcome.stopped,
            secs: outcome.timings.search.as_secs_f64(),
        }),
        Err(e) => out.must(Event::Failed(e.to_string())),
    };
}

/// Takes the commands waiting, holding here while paused; says whether the run should stop
/// (Stop, a dropped [`Worker`], or a UI that has gone, which also sets `gone`).
fn obey(
    commands: &Receiver<Command>,
    cancel: &AtomicBool,
    paused: &mut bool,
    gone: &mut bool,
) -> Control {
    loop {
        let command = if *paused {
            commands.recv().map_err(|_| TryRecvError::Disconnected)
        } else {
            commands.try_recv()
        };
        match command {
            Ok(Command::Pause) => *paused = true,
            Ok(Command::Resume) => *paused = false,
            Ok(Command::Stop) => return Control::Stop,
            Err(TryRecvError::Empty) => break,
            Err(TryRecvError::Disconnected) => {
                *gone = true;
                return Control::Stop;
            }
        }
    }
    if cancel.load(Ordering::Relaxed) {
        *gone = true;
        return Control::Stop;
    }
    Control::Continue
}

/// Runs a job to the end on this thread's worker and collects every event: for tests and the
/// command line's checks. Gives up after `timeout`.
pub fn run_to_end(job: Job, timeout: Duration) -> Vec<Event> {
    let Ok(worker) = Worker::start(job, Arc::new(|| {})) else {
        return Vec::new();
    };
    let deadline = Instant::now() + timeout;
    let mut events = Vec::new();
    while let Some(e) = worker.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
        let last = matches!(e, Event::Finished { .. } | Event::Failed(_));
        events.push(e);
        if last {
            break;
        }
    }
    events
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::ga::GenerationReport;

    fn progress(generation: usize) -> Progress {
        Progress {
            k: 3,
            run: 0,
            report: GenerationReport {
                generation,
                best_fitness: 1.0,
                mean_fitness: 0.5,
                improved: false,
            },
            runs_done: 0,
            runs_total: 1,
            generations: 10,
        }
    }

    fn numbers(e: &Event) -> Vec<usize> {
        match e {
            Event::Generations(batch) => batch.iter().map(|p| p.report.generation).collect(),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn reports_wait_while_the_channel_is_full_and_go_out_together() {
        let (tx, rx) = mpsc::sync_channel(2);
        let mut out = Outbox {
            tx,
            pending: Vec::new(),
            wake: Arc::new(|| {}),
        };
        for g in 0..5 {
            assert!(out.generation(progress(g)).is_ok());
        }
        // Two fitted; three wait in the worker.
        assert_eq!(out.pending.len(), 3);
        assert_eq!(numbers(&rx.recv().unwrap()), [0]);
        assert_eq!(numbers(&rx.recv().unwrap()), [1]);
        // With room again, the next report takes the waiting ones with it, in order.
        assert!(out.generation(progress(5)).is_ok());
        assert_eq!(numbers(&rx.recv().unwrap()), [2, 3, 4, 5]);
        // An event that must arrive goes after every report held back.
        for g in 6..9 {
            assert!(out.generation(progress(g)).is_ok());
        }
        let (reader, rx) = std::thread::scope(|s| {
            let reader = s.spawn(move || {
                let got: Vec<Event> = (0..3).map(|_| rx.recv().unwrap()).collect();
                (got, rx)
            });
            assert!(out.must(Event::Failed("end".into())).is_ok());
            reader.join().unwrap()
        });
        assert_eq!(numbers(&reader[0]), [6]);
        assert_eq!(numbers(&reader[1]), [7]);
        assert!(matches!(&reader[2], Event::Generations(b) if b.len() == 1));
        assert!(matches!(rx.recv().unwrap(), Event::Failed(_)));
        // A receiver that has gone stops the worker.
        drop(rx);
        assert!(out.generation(progress(9)).is_err());
    }
}
