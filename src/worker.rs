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
use crate::run::{self, Capture, Control, Ready, Report, RunSettings};
pub use crate::run::{Progress, Stage};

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
    /// A stage of the hierarchical path starts: a chunk's search, or the merge.
    Stage(Stage),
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
    /// The captures, in the order the result lists them.
    pub captures: Vec<Capture>,
    /// The run's settings.
    pub settings: RunSettings,
}

impl Job {
    /// A job of one capture, read from `path`.
    pub fn one(motion: Arc<Motion>, path: PathBuf, settings: RunSettings) -> Self {
        Self {
            captures: vec![Capture { path, motion }],
            settings,
        }
    }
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
                let threads = search_threads(
                    std::env::var("RAYON_NUM_THREADS").ok().as_deref(),
                    std::thread::available_parallelism().map_or(1, |n| n.get()),
                );
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("ga-worker-{i}"))
                    .build();
                let tx = out.tx.clone();
                let wake = out.wake.clone();
                let path = job
                    .captures
                    .first()
                    .map_or_else(PathBuf::new, |c| c.path.clone());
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
                // A Stop said now ends the table build at once; a pause waits for the search.
                return match commands.lock() {
                    Ok(commands) => obey(&commands, cancel, &mut paused, &mut gone, false),
                    Err(_) => Control::Stop,
                };
            }
            Report::Stage(stage) => out.must(Event::Stage(stage)),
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
            Ok(commands) => obey(&commands, cancel, &mut paused, &mut gone, true),
            Err(_) => Control::Stop,
        }
    };
    let outcome = run::classify(&job.captures, &job.settings, &mut on_report);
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

/// Takes the commands waiting, holding here while paused when `hold` is set; says whether the
/// run should stop (Stop, a dropped [`Worker`], or a UI that has gone, which also sets `gone`).
/// Without `hold` (while a table is built, which cannot wait midway) a pause is only noted in
/// `paused`, for the next call that holds.
fn obey(
    commands: &Receiver<Command>,
    cancel: &AtomicBool,
    paused: &mut bool,
    gone: &mut bool,
    hold: bool,
) -> Control {
    loop {
        let command = if *paused && hold {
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

/// What the app's gallery shows during a search: the best answer so far under the run's own K
/// rule, its class ids matched to the picture before so that a class keeps its colour and its
/// place while its members change. Pure: feed it the run's reports (or the worker's events) in
/// order, for the app or for a bench.
pub mod gallery {
    use std::sync::Arc;

    use pathfinding::kuhn_munkres::kuhn_munkres;
    use pathfinding::matrix::Matrix;

    use crate::analysis::sweep::{KSelection, SweepPoint, choose};
    use crate::report::{ClassOut, Classification};
    use crate::run::Report;

    /// The best classification so far under a K rule, ids matched across updates.
    #[derive(Clone, Debug, Default)]
    pub struct BestSoFar {
        select: KSelection,
        /// The finished K: their curve points and best classifications, in the order they came.
        finished: Vec<(SweepPoint, Arc<Classification>)>,
        /// The newest best of the K running now.
        live: Option<Arc<Classification>>,
        /// The final result, once the search ended.
        result: Option<Arc<Classification>>,
        /// What is shown, ids matched.
        shown: Option<Arc<Classification>>,
    }

    impl BestSoFar {
        /// Nothing yet, for a run that chooses K by `select`.
        pub fn new(select: KSelection) -> Self {
            Self {
                select,
                ..Self::default()
            }
        }

        /// Takes in one of the run's reports.
        pub fn observe(&mut self, report: &Report) {
            match report {
                Report::Best(c) => self.best(c.clone()),
                Report::KFinished(point, c) => self.k_finished(*point, c.clone()),
                Report::Stage(_)
                | Report::Preparing(_)
                | Report::Prepared(_)
                | Report::Generation(_) => {}
            }
        }

        /// A new best of the K running now.
        pub fn best(&mut self, c: Arc<Classification>) {
            self.live = Some(c);
            self.update();
        }

        /// A K finished, with its curve point and its best classification.
        pub fn k_finished(&mut self, point: SweepPoint, c: Arc<Classification>) {
            self.finished.retain(|(p, _)| p.k != point.k);
            self.finished.push((point, c));
            self.live = None;
            self.update();
        }

        /// The search's own answer at its end.
        pub fn finished(&mut self, result: Arc<Classification>) {
            self.result = Some(result);
            self.update();
        }

        /// The classification to show, ids matched to the one shown before.
        pub fn shown(&self) -> Option<&Arc<Classification>> {
            self.shown.as_ref()
        }

        /// The best so far, ids as the search numbered them: the result once there is one,
        /// else the finished K the rule picks, else the running K's newest best.
        pub fn best_unmatched(&self) -> Option<&Arc<Classification>> {
            if let Some(r) = &self.result {
                return Some(r);
            }
            let points: Vec<SweepPoint> = self.finished.iter().map(|(p, _)| *p).collect();
            match choose(&points, self.select) {
                Some(i) => Some(&self.finished[i].1),
                None => self.live.as_ref(),
            }
        }

        fn update(&mut self) {
            let Some(best) = self.best_unmatched().cloned() else {
                return;
            };
            // The same answer again keeps its ids: matching a partition to itself is the
            // identity.
            let matched = match self.shown.as_deref() {
                Some(before) => match_ids(before, &best),
                None => (*best).clone(),
            };
            self.shown = Some(Arc::new(matched));
        }
    }

    /// Frames each class of `a` shares with each class of `b`: `overlap[class of a][class of
    /// b]`. Both list their segments capture by capture, in time order; either may leave frames
    /// out (a hierarchical search still running holds only the chunks it has finished).
    pub fn overlap(a: &Classification, b: &Classification) -> Vec<Vec<usize>> {
        let mut table = vec![vec![0; b.classes.len()]; a.classes.len()];
        let (mut i, mut j) = (0, 0);
        while i < a.segments.len() && j < b.segments.len() {
            let (s, t) = (a.segments[i], b.segments[j]);
            let shared = s.end_frame.min(t.end_frame);
            let from = s.start_frame.max(t.start_frame);
            if s.capture == t.capture
                && shared > from
                && let Some(row) = table.get_mut(s.class)
                && let Some(cell) = row.get_mut(t.class)
            {
                *cell += shared - from;
            }
            if (s.capture, s.end_frame) <= (t.capture, t.end_frame) {
                i += 1;
            } else {
                j += 1;
            }
        }
        table
    }

    /// `next` with its class ids renumbered (still 0 to K - 1) to share as many frames as they
    /// can with the classes of the same id in `before`: an optimal assignment (Kuhn–Munkres on
    /// the frames shared). A class with nothing in common takes an id left free.
    pub fn match_ids(before: &Classification, next: &Classification) -> Classification {
        let k = next.classes.len();
        if k == 0 {
            return next.clone();
        }
        let shared = overlap(next, before);
        let weights = Matrix::from_fn(k, k, |(class, id)| {
            shared[class].get(id).map_or(0, |&f| f as i64)
        });
        let (_, id_of) = kuhn_munkres(&weights);
        let mut out = next.clone();
        for s in &mut out.segments {
            s.class = id_of[s.class];
        }
        let mut classes: Vec<ClassOut> = next
            .classes
            .iter()
            .map(|c| ClassOut {
                id: id_of[c.id],
                ..c.clone()
            })
            .collect();
        classes.sort_by_key(|c| c.id);
        out.classes = classes;
        out
    }
}

/// The most search threads `RAYON_NUM_THREADS` may ask the app for.
pub const MAX_SEARCH_THREADS: usize = 256;

/// How many threads the app's search runs on, on a machine of `cores`: one fewer than the
/// machine, so the UI thread always has a core of its own, unless `rayon_num_threads` (the
/// value of `RAYON_NUM_THREADS`, which sets the command line's threads too) is a whole number
/// from 1 to [`MAX_SEARCH_THREADS`]. Anything else there, as for rayon, means the default.
pub fn search_threads(rayon_num_threads: Option<&str>, cores: usize) -> usize {
    rayon_num_threads
        .and_then(threads_asked)
        .unwrap_or_else(|| cores.saturating_sub(1).max(1))
}

/// The thread count a value of `RAYON_NUM_THREADS` asks for, if it is a whole number (spaces
/// around it allowed) from 1 to [`MAX_SEARCH_THREADS`]; the app and the command line both read
/// the variable through this.
pub fn threads_asked(rayon_num_threads: &str) -> Option<usize> {
    rayon_num_threads
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|n| (1..=MAX_SEARCH_THREADS).contains(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::ga::GenerationReport;

    #[test]
    fn the_search_leaves_the_ui_a_core_unless_told_otherwise() {
        assert_eq!(search_threads(None, 8), 7);
        assert_eq!(search_threads(None, 2), 1);
        assert_eq!(search_threads(None, 1), 1);
        assert_eq!(search_threads(Some("3"), 2), 3);
        assert_eq!(search_threads(Some(" 4 "), 2), 4);
        assert_eq!(search_threads(Some("256"), 2), 256);
        for ignored in ["0", "257", "-1", "two", "", "1e3"] {
            assert_eq!(search_threads(Some(ignored), 4), 3, "{ignored:?}");
        }
    }

    fn progress(generation: usize) -> Progress {
        Progress {
            stage: crate::run::Stage::Direct,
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

#[cfg(test)]
mod gallery_tests {
    use std::sync::Arc;

    use super::gallery::{BestSoFar, match_ids};
    use crate::analysis::sweep::choose;
    use crate::analysis::sweep::{KSelection, SweepPoint};
    use crate::report::{
        CaptureInfo, ClassOut, Classification, RunParams, SCHEMA, SegmentOut, StopReason,
    };

    /// A classification of 10-frame segments in the classes given, ids as given.
    fn classes(of: &[usize], fitness: f64) -> Classification {
        let segments: Vec<SegmentOut> = of
            .iter()
            .enumerate()
            .map(|(i, &class)| SegmentOut {
                capture: 0,
                start_frame: i * 10,
                end_frame: i * 10 + 10,
                class,
            })
            .collect();
        let k = of.iter().max().map_or(0, |m| m + 1);
        let classes = (0..k)
            .map(|id| {
                let members: Vec<usize> = (0..of.len()).filter(|&i| of[i] == id).collect();
                ClassOut {
                    id,
                    medoid_segment: members[0],
                    members,
                }
            })
            .collect();
        Classification {
            schema: SCHEMA.into(),
            captures: vec![CaptureInfo {
                path: "t".into(),
                frames: of.len() * 10,
                frame_time_secs: 0.1,
                fingerprint: None,
            }],
            search: Default::default(),
            params: RunParams::default(),
            k,
            fitness,
            compression: 0.5,
            reconstruction_error: 0.5,
            stop_reason: StopReason::Running,
            segments,
            classes,
            sweep: Vec::new(),
            history: Vec::new(),
        }
    }

    /// A classification of two 60-frame captures holding the segments given, `(capture,
    /// start, end, class)`: maybe not all of them, as a hierarchical search still running.
    fn of_captures(segments: &[(usize, usize, usize, usize)], fitness: f64) -> Classification {
        let mut c = classes(&[], fitness);
        c.captures = vec![c.captures[0].clone(); 2];
        for info in &mut c.captures {
            info.frames = 60;
        }
        c.segments = segments
            .iter()
            .map(|&(capture, start_frame, end_frame, class)| SegmentOut {
                capture,
                start_frame,
                end_frame,
                class,
            })
            .collect();
        c.k = segments.iter().map(|s| s.3 + 1).max().unwrap_or(0);
        c.classes = (0..c.k)
            .map(|id| {
                let members: Vec<usize> = (0..segments.len())
                    .filter(|&i| segments[i].3 == id)
                    .collect();
                ClassOut {
                    id,
                    medoid_segment: members[0],
                    members,
                }
            })
            .collect();
        c
    }

    #[test]
    fn frames_are_shared_only_within_a_capture_and_gaps_share_nothing() {
        // Capture 0 frames 0..30 and capture 1 frames 0..30 are both "class 0" in `a`; `b`
        // holds capture 1 only (its first chunk done), frames 0..30 there as class 1.
        let a = of_captures(
            &[(0, 0, 30, 0), (0, 30, 60, 1), (1, 0, 30, 0), (1, 30, 60, 1)],
            1.0,
        );
        let b = of_captures(&[(1, 0, 20, 1), (1, 20, 30, 0)], 1.0);
        assert_eq!(super::gallery::overlap(&a, &b), [[10, 20], [0, 0]]);
        assert_eq!(super::gallery::overlap(&b, &a), [[10, 0], [20, 0]]);
    }

    #[test]
    fn chunks_show_as_they_finish_and_the_merge_keeps_their_ids() {
        let mut g = BestSoFar::new(KSelection::LogKnee);
        // The first chunk (capture 0, frames 0..60) finishes: its classes show.
        g.best(Arc::new(of_captures(&[(0, 0, 30, 0), (0, 30, 60, 1)], 1.0)));
        assert_eq!(ids(g.shown().unwrap()), [0, 1]);
        // The second chunk (capture 1) finishes: both chunks merged, numbered otherwise.
        g.best(Arc::new(of_captures(
            &[(0, 0, 30, 1), (0, 30, 60, 0), (1, 0, 60, 1)],
            1.0,
        )));
        assert_eq!(ids(g.shown().unwrap()), [0, 1, 0]);
        // The merge's K arrive at the end, numbered otherwise again: the ids stay.
        let merged = Arc::new(of_captures(
            &[(0, 0, 30, 1), (0, 30, 60, 0), (1, 0, 60, 1)],
            2.0,
        ));
        g.k_finished(point(2, 2.0, 0.1), merged.clone());
        let shown = g.shown().unwrap();
        assert_eq!(ids(shown), [0, 1, 0]);
        assert_eq!(shown.check_classes(), Ok(()));
        g.finished(merged);
        assert_eq!(ids(g.shown().unwrap()), [0, 1, 0]);
    }

    fn ids(c: &Classification) -> Vec<usize> {
        c.segments.iter().map(|s| s.class).collect()
    }

    #[test]
    fn matching_undoes_a_renumbering_and_keeps_the_classes_valid() {
        let before = classes(&[0, 0, 1, 1, 2, 2], 1.0);
        // The same movements numbered otherwise, one segment moved from class "0" to "2".
        let next = classes(&[2, 0, 1, 1, 0, 0], 1.0);
        let matched = match_ids(&before, &next);
        assert_eq!(ids(&matched), [0, 2, 1, 1, 2, 2]);
        assert_eq!(matched.check_classes(), Ok(()));
        // Each class keeps its members and medoid under its new id.
        let class_of_segment_4 = matched.segments[4].class;
        assert!(matched.classes[class_of_segment_4].members.contains(&4));
    }

    #[test]
    fn a_new_class_takes_a_free_id_and_the_rest_keep_theirs() {
        let before = classes(&[0, 0, 1, 1, 1, 1], 1.0);
        // Class 1 splits: its last segment becomes a new class, numbered 0 by the search; the
        // larger part keeps id 1.
        let next = classes(&[1, 1, 2, 2, 2, 0], 1.0);
        let matched = match_ids(&before, &next);
        assert_eq!(ids(&matched), [0, 0, 1, 1, 1, 2]);
        assert_eq!(matched.check_classes(), Ok(()));
    }

    fn point(k: usize, fitness: f64, error: f64) -> SweepPoint {
        SweepPoint {
            k,
            best_fitness: fitness,
            silhouette: 0.0,
            compression: 0.5,
            reconstruction_error: error,
        }
    }

    #[test]
    fn the_rule_picks_among_finished_k_as_the_sweep_does() {
        let points = [point(2, 3.0, 0.5), point(3, 5.0, 0.2), point(4, 4.0, 0.15)];
        assert_eq!(choose(&points, KSelection::Fitness), Some(1));
        assert_eq!(choose(&[], KSelection::Fitness), None);
        // The log knee: 0.2 sits far below the chord from 0.5 to 0.15.
        assert_eq!(choose(&points, KSelection::LogKnee), Some(1));
    }

    #[test]
    fn the_gallery_stays_on_the_best_finished_k_while_a_worse_one_runs() {
        let mut g = BestSoFar::new(KSelection::Fitness);
        // K = 2 runs: its bests show as they come.
        g.best(Arc::new(classes(&[0, 0, 1, 1, 1, 1], 2.0)));
        assert_eq!(g.shown().unwrap().k, 2);
        let k2 = Arc::new(classes(&[1, 1, 0, 0, 0, 0], 3.0));
        g.k_finished(point(2, 3.0, 0.4), k2);
        // Ids follow the picture before: the search's renumbering is undone.
        assert_eq!(ids(g.shown().unwrap()), [0, 0, 1, 1, 1, 1]);
        // K = 3 runs with a lower fitness so far: K = 2 stays.
        g.best(Arc::new(classes(&[0, 1, 2, 2, 2, 2], 1.0)));
        assert_eq!(g.shown().unwrap().k, 2);
        // K = 3 finishes better: it shows, with the classes it shares keeping their ids.
        g.k_finished(
            point(3, 4.0, 0.2),
            Arc::new(classes(&[2, 2, 0, 0, 1, 1], 4.0)),
        );
        let shown = g.shown().unwrap();
        assert_eq!(shown.k, 3);
        assert_eq!(&ids(shown)[..2], [0, 0]);
        assert_eq!(shown.check_classes(), Ok(()));
    }
}
