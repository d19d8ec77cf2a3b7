//! The panels. Each reads a [`View`] of the app and pushes [`Action`]s; the app applies them after
//! the pass. Only the parameters panel edits state directly (the settings of the next run); the
//! gallery and the viewport also get the pictures, which render and cache their textures.

use std::path::PathBuf;
use std::sync::Arc;

use eframe::egui::{self, Color32, RichText, Sense, Vec2};
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints, Points, VLine};

use super::app::{Authoring, FrameTimes};
use super::commands::{Action, Capture, Loading, Message};
use super::pictures::{Pictures, StripKey};
use super::playback::{PlaySource, Playback};
use super::run::{Run, RunStatus};
use crate::analysis::features::JointCompare;
use crate::analysis::sweep::KSelection;
use crate::render::geometry::{self, Orbit, Scene, class_color_srgb};
use crate::render::gpu::Look;
use crate::report::{ClassOut, Classification, SegmentOut};
use crate::run::{Hierarchical, Mode, RunSettings, Stage};
use crate::text::count;

/// What the panels read: the app's state for this pass.
pub struct View<'a> {
    /// The open captures, in the order a run lists them.
    pub captures: &'a [Capture],
    /// Captures loading in the background.
    pub loading: Option<&'a Loading>,
    /// The run.
    pub run: Option<&'a Run>,
    /// The classification the gallery and band show.
    pub shown: Option<&'a Arc<Classification>>,
    /// The K picked on the sweep plot, if one was.
    pub show_k: Option<usize>,
    /// The viewport's playback.
    pub playback: Option<&'a Playback>,
    /// The timeline and its authored motion.
    pub authoring: &'a Authoring,
    /// The viewport's camera.
    pub orbit: Orbit,
    /// Recent files, most recent first.
    pub recent: &'a [PathBuf],
    /// The banner.
    pub message: Option<&'a Message>,
    /// UI frame times during runs.
    pub frame_times: &'a FrameTimes,
}

impl View<'_> {
    fn active(&self) -> bool {
        self.run.is_some_and(Run::is_active)
    }

    /// The first open capture.
    pub fn first(&self) -> Option<&Capture> {
        self.captures.first()
    }

    /// The file name of capture `i`, when several are open (to say which a segment is of).
    pub fn capture_name(&self, i: usize) -> Option<String> {
        (self.captures.len() > 1)
            .then(|| self.captures.get(i).map(Capture::name))
            .flatten()
    }
}

/// Queues an edit a panel made to its own view state (camera, transport, timeline view) before
/// the other actions: it is applied first, as when panels changed that state during the pass.
pub fn push_first(actions: &mut Vec<Action>, action: Action) {
    actions.insert(0, action);
}

/// The colour of class `i` for egui.
pub fn class_color32(i: usize) -> Color32 {
    let [r, g, b] = class_color_srgb(i);
    Color32::from_rgb(r, g, b)
}

/// The viewport's share of the central panel at first, in points (the user drags the split).
pub const VIEWPORT_HEIGHT: f32 = 230.0;

/// The viewport's height this frame: the user's, kept in egui's memory, within the room.
fn split_ui(ui: &egui::Ui) -> f32 {
    let id = egui::Id::unique("repertoire viewport height");
    let wanted = ui
        .data(|d| d.get_temp::<f32>(id))
        .unwrap_or(VIEWPORT_HEIGHT);
    wanted.clamp(100.0, (ui.available_height() - 140.0).max(100.0))
}

/// The bar between the viewport and the gallery: drag it to share the room otherwise.
fn split_handle_ui(ui: &mut egui::Ui, height: f32) {
    let id = egui::Id::unique("repertoire viewport height");
    let (rect, response) =
        ui.allocate_exact_size(Vec2::new(ui.available_width(), 8.0), Sense::drag());
    let response = response
        .on_hover_cursor(egui::CursorIcon::ResizeVertical)
        .on_hover_text("Drag to give the viewport or the gallery more room");
    let stroke = if response.hovered() || response.dragged() {
        ui.visuals().widgets.hovered.fg_stroke
    } else {
        ui.visuals().widgets.noninteractive.bg_stroke
    };
    ui.painter().hline(rect.x_range(), rect.center().y, stroke);
    if response.dragged() {
        let dy = response.drag_delta().y;
        ui.data_mut(|d| d.insert_temp(id, height + dy));
    }
}

/// Draws every panel.
pub fn show(
    v: &View<'_>,
    settings: &mut RunSettings,
    mut pictures: Option<&mut Pictures>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    if let Some(p) = pictures.as_deref_mut() {
        p.begin_frame();
    }
    egui::Panel::top("menu").show(ui, |ui| menu_ui(v, ui, actions));
    egui::Panel::left("parameters")
        .resizable(false)
        .exact_size(250.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| parameters_ui(v, settings, ui, actions));
        });
    egui::Panel::right("plots")
        .resizable(true)
        .default_size(360.0)
        .show(ui, |ui| plots_ui(v, ui, actions));
    egui::Panel::bottom("band")
        .exact_size(band_height(v.captures.len()))
        .show(ui, |ui| band_ui(v, ui, actions));
    egui::Panel::bottom("timeline")
        .exact_size(112.0)
        .show(ui, |ui| super::timeline::timeline_ui(v, ui, actions));
    egui::CentralPanel::default_margins().show(ui, |ui| {
        // A split the user drags: the viewport above, the gallery below, which starts with the
        // larger share so that several classes fit.
        let height = split_ui(ui);
        ui.allocate_ui(Vec2::new(ui.available_width(), height), |ui| {
            viewport_ui(v, pictures.as_deref_mut(), ui, actions)
        });
        split_handle_ui(ui, height);
        gallery_ui(v, pictures.as_deref_mut(), ui, actions);
    });
    // Strips left for later frames: come back for them.
    if pictures.is_some_and(|p| !p.idle()) {
        ui.ctx().request_repaint();
    }
}

fn menu_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu_ui(v, ui, actions));
        ui.separator();
        capture_line_ui(v, ui);
    });
    if let Some(m) = v.message {
        banner_ui(m, ui, actions);
    }
}

fn file_menu_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    if ui
        .button("Open…")
        .on_hover_text("Open one capture, or several (with the same skeleton) to classify together")
        .clicked()
    {
        actions.push(Action::OpenDialog);
    }
    ui.menu_button("Open recent", |ui| {
        if v.recent.is_empty() {
            ui.label("(none yet)");
        }
        for path in v.recent {
            if ui.button(path.display().to_string()).clicked() {
                actions.push(Action::Open(vec![path.clone()]));
            }
        }
    });
    ui.separator();
    let has_result = v.shown.is_some();
    if ui
        .add_enabled(has_result, egui::Button::new("Export class sheet (PNG)…"))
        .clicked()
    {
        actions.push(Action::ExportSheetDialog);
    }
    if ui
        .add_enabled(has_result, egui::Button::new("Save classification (JSON)…"))
        .clicked()
    {
        actions.push(Action::SaveResultDialog);
    }
    ui.separator();
    if ui.button("Open project…").clicked() {
        actions.push(Action::OpenProjectDialog);
    }
    if ui
        .add_enabled(v.first().is_some(), egui::Button::new("Save project…"))
        .clicked()
    {
        actions.push(Action::SaveProjectDialog);
    }
    if ui
        .add_enabled(
            v.authoring.motion().is_some(),
            egui::Button::new("Export timeline (BVH)…"),
        )
        .clicked()
    {
        actions.push(Action::ExportBvhDialog);
    }
}

/// The captures' names and sizes, and the loading bar.
fn capture_line_ui(v: &View<'_>, ui: &mut egui::Ui) {
    match v.captures {
        [] => {
            ui.label("no capture open");
        }
        [c] => {
            let m = &c.motion;
            ui.label(RichText::new(file_name(&c.path)).strong());
            ui.label(format!(
                "{} · {} fps · {:.1} s · {}",
                count(m.len_frames(), "frame"),
                fps_text(m.fps()),
                m.duration_secs(),
                count(m.skeleton().len(), "joint")
            ));
        }
        [first, rest @ ..] => {
            let frames: usize = v.captures.iter().map(|c| c.motion.len_frames()).sum();
            let secs: f64 = v.captures.iter().map(|c| c.motion.duration_secs()).sum();
            let each = v
                .captures
                .iter()
                .map(|c| {
                    format!(
                        "{}: {}, {:.1} s",
                        c.path.display(),
                        count(c.motion.len_frames(), "frame"),
                        c.motion.duration_secs()
                    )
                })
                .collect::<Vec<_>>()
                .join("\n");
            ui.label(RichText::new(format!("{} + {} more", first.name(), rest.len())).strong())
                .on_hover_text(each);
            ui.label(format!(
                "{} captures · {} · {} fps · {secs:.1} s · {}",
                v.captures.len(),
                count(frames, "frame"),
                fps_text(first.motion.fps()),
                count(first.motion.skeleton().len(), "joint")
            ));
        }
    }
    if let Some(loading) = v.loading {
        ui.separator();
        ui.label(format!("loading {}", loading.label()));
        ui.add(
            egui::ProgressBar::new(loading.fraction())
                .desired_width(160.0)
                .show_percentage(),
        );
    }
}

fn banner_ui(m: &Message, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let (fill, text) = if m.error {
        (Color32::from_rgb(120, 30, 30), "Error: ")
    } else if m.warning {
        (Color32::from_rgb(120, 84, 20), "Warning: ")
    } else {
        (Color32::from_rgb(40, 70, 110), "")
    };
    egui::Frame::new()
        .fill(fill)
        .inner_margin(6.0)
        .show(ui, |ui| {
            // The button first, so a long message wraps beside it instead of pushing it (and its
            // own end) past the window's edge.
            ui.horizontal_top(|ui| {
                if ui.small_button("Dismiss").clicked() {
                    actions.push(Action::DismissMessage);
                }
                ui.add(
                    egui::Label::new(
                        RichText::new(format!("{text}{}", m.text)).color(Color32::WHITE),
                    )
                    .wrap(),
                );
            });
        });
}

/// A frame rate for the header: whole frames a second, with decimals only below 10 (a capture
/// of one frame a minute reads 0.017 fps, not 0).
fn fps_text(fps: f64) -> String {
    if fps >= 10.0 {
        format!("{fps:.0}")
    } else if fps >= 0.1 {
        format!("{fps:.2}")
    } else {
        format!("{fps:.4}")
    }
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

fn parameters_ui(v: &View<'_>, s: &mut RunSettings, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let active = v.active();
    ui.heading("Parameters");
    ui.add_enabled_ui(!active, |ui| {
        mode_and_k_ui(s, ui);
        numbers_ui(s, v.captures.len(), ui);
    });
    ui.add_space(6.0);
    run_buttons_ui(v, ui, actions);
    if let Some(run) = v.run {
        progress_ui(run, ui);
    }
    if let Some(c) = v.shown {
        ui.separator();
        ui.label(format!(
            "K = {}   F = {:.4}\nR = {:.4}   E' = {:.4}\n{}",
            c.k,
            c.fitness,
            c.compression,
            c.reconstruction_error,
            count(c.segments.len(), "segment")
        ));
    }
    if let Some((median, p95, _)) = v.frame_times.summary() {
        ui.separator();
        let shown = v
            .frame_times
            .frames_per_sec()
            .map(|f| format!("{f:.0} frames a second, "))
            .unwrap_or_default();
        ui.label(
            RichText::new(format!(
                "UI during runs: {shown}UI pass median {median:.1} ms, p95 {p95:.1} ms"
            ))
            .small(),
        );
    }
}

/// The mode and how K is chosen. With [`numbers_ui`], the only place the settings' fields are
/// edited.
fn mode_and_k_ui(s: &mut RunSettings, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        let label = ui.label("Mode");
        let before = s.mode;
        egui::ComboBox::from_id_salt("mode")
            .selected_text(match s.mode {
                Mode::Default => "Default (improved)",
                Mode::Faithful => "Faithful (the paper)",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut s.mode, Mode::Default, "Default (improved)");
                ui.selectable_value(&mut s.mode, Mode::Faithful, "Faithful (the paper)");
            })
            .response
            .labelled_by(label.id);
        if s.mode != before {
            // Each mode has its own defaults; keep the user's seed and K choice.
            let (seed, k) = (s.seed, s.k);
            *s = RunSettings {
                seed,
                k,
                ..RunSettings::for_mode(s.mode)
            };
        }
    });
    let mut auto = s.k.is_none();
    let how = match s.k_select() {
        KSelection::LogKnee => {
            "Runs every K of the range and takes the knee of E' on a log scale: the K \
             farthest below the chord from the first K to the last (see the bottom plot)"
        }
        KSelection::Knee => "Runs every K of the range and takes the knee of E' (L-method)",
        KSelection::Silhouette => "Runs every K of the range and takes the best silhouette",
        KSelection::Fitness => {
            "Runs every K of the range and takes the highest fitness F (the paper's section 6)"
        }
    };
    ui.checkbox(&mut auto, "Choose K automatically")
        .on_hover_text(how);
    if auto {
        s.k = None;
        // The range shown is the mode's until the user changes it.
        let before = s.k_range();
        let mut range = before;
        ui.horizontal(|ui| {
            let from = ui.label("K from");
            count_value(ui, &mut range.0, "--k-range end").labelled_by(from.id);
            let to = ui.label("to");
            count_value(ui, &mut range.1, "--k-range end").labelled_by(to.id);
        });
        range.1 = range.1.max(range.0);
        if range != before {
            s.k_range = Some(range);
        }
    } else {
        let mut k = s.k.unwrap_or(6);
        ui.horizontal(|ui| {
            let label = ui.label("K");
            count_value(ui, &mut k, "--k").labelled_by(label.id);
        });
        s.k = Some(k);
    }
}

/// The numeric settings, one labelled row each; a default that depends on the number of open
/// captures shows the value a run of them would take.
fn numbers_ui(s: &mut RunSettings, captures: usize, ui: &mut egui::Ui) {
    egui::Grid::new("numbers").num_columns(2).show(ui, |ui| {
        let row = |ui: &mut egui::Ui,
                   text: &str,
                   widget: &mut dyn FnMut(&mut egui::Ui) -> egui::Response| {
            let label = ui.label(text);
            widget(ui).labelled_by(label.id);
            ui.end_row();
        };
        row(ui, "w", &mut |ui| {
            // A value set elsewhere (a project of a command-line run) is shown as it is; the
            // slider is short enough for four decimals to fit beside it in the panel.
            ui.spacing_mut().slider_width = 70.0;
            ui.add(
                egui::Slider::new(&mut s.omega, 0.01..=1.0)
                    .min_decimals(2)
                    .max_decimals(4)
                    .clamping(egui::SliderClamping::Edits),
            )
        });
        row(ui, "Cut every (s)", &mut |ui| {
            // The mode's spacing until the user changes it.
            let mut secs = s.cut_every_secs();
            let response = number_value(ui, &mut secs, "--cut-every-secs", 0.05, (2, 3));
            if response.changed() {
                s.cut_every_secs = Some(secs);
            }
            response
        });
        row(ui, "Pose context (s)", &mut |ui| {
            seconds_ui(
                ui,
                s.for_captures(captures).context_secs(),
                &mut s.context_secs,
                "--context-secs",
                "Each pose is compared with the poses this many seconds either side of it, so \
                 that one phase of a movement still looks like that movement (0: single poses; \
                 by default 0.5, or 1 with several captures open)",
            )
        });
        row(ui, "Refine cuts (s)", &mut |ui| {
            seconds_ui(
                ui,
                s.refine_secs(),
                &mut s.refine_secs,
                "--refine-secs",
                "Once the search is done, each cut may move this far, frame by frame, to where \
                 the movement changes (0: cuts stay on the candidate cuts)",
            )
        });
        row(ui, "Compare joints", &mut |ui| {
            let name = |c: JointCompare| match c {
                JointCompare::Rotations => "Rotations",
                JointCompare::Directions => "Bone directions",
            };
            let mut compare = s.compare_joints();
            let response = egui::ComboBox::from_id_salt("compare_joints")
                .selected_text(name(compare))
                .show_ui(ui, |ui| {
                    for c in [JointCompare::Rotations, JointCompare::Directions] {
                        ui.selectable_value(&mut compare, c, name(c));
                    }
                })
                .response
                .on_hover_text(
                    "What a pose compares of each joint: its rotation (the paper's), or the \
                     direction of its bone in the body's frame, blind to twist about the bone \
                     and to how each skeleton sets up its rest pose (tried for takes of \
                     several performers: see docs/quality.md)",
                );
            if compare != s.compare_joints() {
                s.compare_joints = Some(compare);
            }
            response
        });
        row(ui, "Population", &mut |ui| {
            count_value(ui, &mut s.population, "--population")
        });
        row(ui, "Generations", &mut |ui| {
            count_value(ui, &mut s.generations, "--generations")
        });
        row(ui, "Elites", &mut |ui| {
            count_value(ui, &mut s.elites, "--elites")
        });
        row(ui, "Patience", &mut |ui| {
            count_value(ui, &mut s.patience, "--patience").on_hover_text(
                "Stop a run after this many generations without improvement (0: never)",
            )
        });
        row(ui, "Seed", &mut |ui| {
            ui.add(egui::DragValue::new(&mut s.seed))
        });
        row(ui, "Analysis fps", &mut |ui| {
            number_value(ui, &mut s.analysis_fps, "--analysis-fps", 0.5, (1, 3))
        });
        row(ui, "Hierarchical", &mut |ui| {
            let name = |h: Hierarchical| match h {
                Hierarchical::Auto => "Auto",
                Hierarchical::On => "On",
                Hierarchical::Off => "Off",
            };
            egui::ComboBox::from_id_salt("hierarchical")
                .selected_text(name(s.hierarchical))
                .show_ui(ui, |ui| {
                    for h in [Hierarchical::Auto, Hierarchical::On, Hierarchical::Off] {
                        ui.selectable_value(&mut s.hierarchical, h, name(h));
                    }
                })
                .response
                .on_hover_text(
                    "A search per chunk, then the chunks' classes merged (the paper's section \
                     7). Auto takes it for several captures, or for one longer than one and a \
                     half chunks; Off searches one capture directly",
                )
        });
        row(ui, "Chunk (s)", &mut |ui| {
            number_value(ui, &mut s.chunk_secs, "--chunk-secs", 1.0, (0, 3))
                .on_hover_text("The length of a chunk on the hierarchical path")
        });
    });
    if s.elites >= s.population {
        s.elites = s.population.saturating_sub(1);
    }
}

/// A count's field, bounded as the command line bounds it
/// ([`RunSettings::COUNT_BOUNDS`]). A value it is given is shown as it is, never clamped by
/// being drawn: a project of a command-line run keeps its settings, and one out of bounds is
/// refused by the run's check with the option named, not changed unseen. What the user enters
/// (dragging, typing, the arrow keys, an accessibility tool) is kept within the bounds.
fn count_value(ui: &mut egui::Ui, value: &mut usize, name: &str) -> egui::Response {
    debug_assert!(
        RunSettings::COUNT_BOUNDS.iter().any(|(n, _, _)| *n == name),
        "{name} has no bounds"
    );
    let (lo, hi) = RunSettings::count_bounds(name);
    let response = ui.add(
        egui::DragValue::new(value)
            .range(lo..=hi)
            .clamp_existing_to_range(false),
    );
    if response.changed() {
        *value = (*value).clamp(lo, hi);
    }
    response
}

/// A number's field, bounded as the command line bounds it ([`RunSettings::BOUNDS`]), and
/// like [`count_value`] never clamping the value it is given, only what the user enters; at
/// least and most decimals shown are `decimals`, and `speed` is the change per point dragged.
fn number_value(
    ui: &mut egui::Ui,
    value: &mut f64,
    name: &str,
    speed: f64,
    decimals: (usize, usize),
) -> egui::Response {
    debug_assert!(
        RunSettings::BOUNDS.iter().any(|(n, _, _)| *n == name),
        "{name} has no bounds"
    );
    let (lo, hi) = RunSettings::number_bounds(name);
    let response = ui.add(
        egui::DragValue::new(value)
            .range(lo..=hi)
            .clamp_existing_to_range(false)
            .speed(speed)
            .min_decimals(decimals.0)
            .max_decimals(decimals.1),
    );
    if response.changed() {
        *value = if value.is_nan() {
            lo
        } else {
            value.clamp(lo, hi)
        };
    }
    response
}

/// A number of seconds, bounded as the option `name` is, that shows the mode's value (`shown`)
/// until the user changes it, which then sets `field`.
fn seconds_ui(
    ui: &mut egui::Ui,
    shown: f64,
    field: &mut Option<f64>,
    name: &str,
    hover: &str,
) -> egui::Response {
    let mut secs = shown;
    let response = number_value(ui, &mut secs, name, 0.05, (2, 3)).on_hover_text(hover);
    if response.changed() {
        *field = Some(secs);
    }
    response
}

/// Run, Pause or Resume, Stop.
fn run_buttons_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let active = v.active();
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!v.captures.is_empty() && !active, egui::Button::new("Run"))
            .clicked()
        {
            actions.push(Action::Run);
        }
        match v.run.map(Run::status) {
            Some(RunStatus::Running) => {
                if ui.button("Pause").clicked() {
                    actions.push(Action::Pause);
                }
            }
            Some(RunStatus::Paused) => {
                if ui.button("Resume").clicked() {
                    actions.push(Action::Resume);
                }
            }
            _ => {
                ui.add_enabled(false, egui::Button::new("Pause"));
            }
        }
        if ui.add_enabled(active, egui::Button::new("Stop")).clicked() {
            actions.push(Action::Stop);
        }
    });
}

fn progress_ui(run: &Run, ui: &mut egui::Ui) {
    // On the hierarchical path, which chunk is searched (or that the chunks are merged).
    let stage = match run.stage() {
        Some(Stage::Chunk { index, of }) => Some(format!("Chunk {} of {of}", index + 1)),
        Some(Stage::Merge) => Some("Merging the chunks' classes".to_string()),
        Some(Stage::Direct) | None => None,
    };
    if let Some(stage) = &stage
        && run.is_active()
    {
        ui.label(RichText::new(stage).strong());
    }
    match run.status() {
        RunStatus::Preparing(f) => {
            ui.label("Preparing the distance table…");
            ui.add(egui::ProgressBar::new(*f as f32).show_percentage());
        }
        RunStatus::Running | RunStatus::Paused => {
            if run.stage() == Some(Stage::Merge) {
                let ks = run.ks().len().max(1);
                ui.label(format!("K {} of {ks} merged", run.sweep().len().min(ks)));
                let done = run.sweep().len() as f32 / ks as f32;
                ui.add(egui::ProgressBar::new(done.min(1.0)));
            } else if let Some(p) = run.latest() {
                let eta = run
                    .eta_secs()
                    .map(|s| format!(", at most {} left", fmt_secs(s)))
                    .unwrap_or_default();
                ui.label(format!(
                    "K = {} (run {} of {}), generation {}{eta}",
                    p.k,
                    p.runs_done + 1,
                    p.runs_total,
                    p.report.generation
                ));
                ui.add(egui::ProgressBar::new(p.fraction() as f32).show_percentage());
            }
            if run.status() == &RunStatus::Paused {
                ui.label("Paused");
            }
        }
        RunStatus::Finished => {
            ui.label(match run.search_secs() {
                Some(s) if !run.loaded() => format!("Finished in {}", fmt_secs(s)),
                _ => "Loaded from the project".to_string(),
            });
        }
        RunStatus::Stopped => {
            ui.label(if run.shown(None).is_some() {
                "Stopped: showing the best so far"
            } else {
                "Stopped before the search had found classes"
            });
        }
        RunStatus::Failed(_) => {
            ui.colored_label(Color32::LIGHT_RED, "The run failed (see above)");
        }
        RunStatus::Idle => {}
    }
    if let Some(w) = run.warning() {
        ui.label(RichText::new(w).small());
    }
}

fn fmt_secs(s: f64) -> String {
    if s >= 90.0 {
        format!("{:.0} min {:02.0} s", (s / 60.0).floor(), s % 60.0)
    } else {
        format!("{s:.1} s")
    }
}

/// R and E' against `x`, from `[x, R, E']` points, with a red line at `marked`.
fn r_and_e_plot(
    ui: &mut egui::Ui,
    title: &str,
    x_label: &str,
    height: f32,
    points: impl Iterator<Item = [f64; 3]> + Clone,
    marked: Option<f64>,
) {
    ui.label(RichText::new(title).strong());
    Plot::new("quality")
        .height(height)
        .legend(Legend::default())
        .x_axis_label(x_label)
        .allow_scroll(false)
        .show(ui, |plot| {
            let r: PlotPoints = points.clone().map(|[x, r, _]| [x, r]).collect();
            let e: PlotPoints = points.map(|[x, _, e]| [x, e]).collect();
            plot.line(Line::new("R (compression)", r));
            plot.line(Line::new("E' (reconstruction error)", e));
            if let Some(x) = marked {
                plot.vline(VLine::new("", x).color(Color32::RED));
            }
        });
}

/// E' per K on a log scale, with the chord from the first K to the last once the sweep is done:
/// the default mode chooses the K farthest below that chord ([`KSelection::LogKnee`]), so the
/// user sees why.
fn log_knee_plot(run: &Run, chosen: Option<usize>, height: f32, ui: &mut egui::Ui) {
    ui.label(RichText::new("E' per K, log scale").strong())
        .on_hover_text(
            "K is the point farthest below the dashed chord from the first K to the last",
        );
    let points: Vec<[f64; 2]> = run
        .sweep()
        .iter()
        .filter(|p| p.reconstruction_error > 0.0)
        .map(|p| [p.k as f64, p.reconstruction_error.log10()])
        .collect();
    // No legend: the panel is narrow, and the title and its hover text say what is drawn.
    Plot::new("quality")
        .height(height)
        .x_axis_label("K")
        .y_axis_formatter(|mark, _| format!("{:.1e}", 10f64.powf(mark.value)))
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.line(Line::new(
                "E' (reconstruction error)",
                PlotPoints::from(points.clone()),
            ));
            plot.points(Points::new("", PlotPoints::from(points.clone())).radius(3.0));
            if run.result().is_some() && points.len() >= 3 {
                let chord = vec![points[0], points[points.len() - 1]];
                plot.line(
                    Line::new("chord", PlotPoints::from(chord))
                        .color(Color32::GRAY)
                        .style(LineStyle::dashed_loose()),
                );
            }
            if let Some(k) = chosen {
                plot.vline(VLine::new("", k as f64).color(Color32::RED));
            }
        });
}

fn plots_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let Some(run) = v.run else {
        ui.label("Plots appear when a run starts.");
        return;
    };
    // Room for the three titles, one of which wraps in the narrow panel, and their spacing.
    let height = ((ui.available_height() - 96.0) / 3.0).max(100.0);
    fitness_plot(v, run, height, ui);
    if run.ks().len() > 1 {
        sweep_plots(run, height, ui, actions);
    } else {
        let points = run.quality().iter().copied();
        r_and_e_plot(
            ui,
            "R and E' of each new best",
            "generation",
            height,
            points,
            None,
        );
    }
    if v.show_k.is_some() && ui.button("Show the chosen K again").clicked() {
        actions.push(Action::ShowK(None));
    }
}

/// The most points a fitness line is drawn with: a longer run is drawn at an even stride of its
/// generations (its last one always), so that a run of a million generations stays cheap to draw.
pub const PLOT_POINTS: usize = 2000;

/// `points` at an even stride, at most about [`PLOT_POINTS`] of them and always the last.
pub fn thinned<T: Copy>(points: &[T]) -> Vec<T> {
    if points.len() <= PLOT_POINTS {
        return points.to_vec();
    }
    let step = points.len().div_ceil(PLOT_POINTS);
    let mut out: Vec<T> = points.iter().step_by(step).copied().collect();
    if !(points.len() - 1).is_multiple_of(step) {
        out.extend(points.last().copied());
    }
    out
}

/// Best and mean fitness per generation: while the search runs, of the run in progress; after
/// it, of the run of the K shown.
fn fitness_plot(v: &View<'_>, run: &Run, height: f32, ui: &mut egui::Ui) {
    let finished_run = (!run.is_active())
        .then_some(v.shown)
        .flatten()
        .filter(|c| !c.history.is_empty());
    // The run plotted: the shown classification's own, or the GA run of the latest report (on
    // the hierarchical path, a chunk's: said so, also once the search has ended).
    let (k_now, chunk, history): (Option<usize>, Option<Stage>, Vec<[f64; 3]>) = match finished_run
    {
        Some(c) => (
            Some(c.k),
            None,
            thinned(&c.history)
                .iter()
                .map(|h| [h.generation as f64, h.best_fitness, h.mean_fitness])
                .collect(),
        ),
        None => (
            run.latest().map(|p| p.k),
            run.latest().map(|p| p.stage),
            thinned(run.history()),
        ),
    };
    ui.label(
        RichText::new(match (k_now, chunk) {
            (Some(k), Some(Stage::Chunk { index, of })) => {
                format!(
                    "Fitness per generation (chunk {} of {of}, K = {k})",
                    index + 1
                )
            }
            (Some(k), _) => format!("Fitness per generation (K = {k})"),
            (None, _) => "Fitness per generation".to_string(),
        })
        .strong(),
    );
    Plot::new("fitness")
        .height(height)
        .legend(Legend::default())
        .x_axis_label("generation")
        .allow_scroll(false)
        .show(ui, |plot| {
            let best: PlotPoints = history.iter().map(|h| [h[0], h[1]]).collect();
            let mean: PlotPoints = history.iter().map(|h| [h[0], h[2]]).collect();
            plot.line(Line::new("best", best).color(Color32::from_rgb(31, 119, 180)));
            plot.line(Line::new("mean", mean).color(Color32::from_rgb(255, 127, 14)));
        });
}

/// The best fitness per K (click a point to show its K), then E' or R and E' per K.
fn sweep_plots(run: &Run, height: f32, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    ui.label(RichText::new("Best per K (click a point to show it)").strong());
    let chosen = run.result().map(|r| r.k);
    let response = Plot::new("sweep")
        .height(height)
        .legend(Legend::default())
        .x_axis_label("K")
        .allow_scroll(false)
        .show(ui, |plot| {
            let f: Vec<[f64; 2]> = run
                .sweep()
                .iter()
                .map(|p| [p.k as f64, p.best_fitness])
                .collect();
            plot.line(Line::new("best F", PlotPoints::from(f.clone())));
            plot.points(Points::new("", PlotPoints::from(f)).radius(3.0));
            if let Some(k) = chosen {
                plot.vline(VLine::new(format!("chosen K = {k}"), k as f64).color(Color32::RED));
            }
            plot.pointer_coordinate()
        });
    if response.response.clicked()
        && let Some(at) = response.inner
    {
        let k = at.x.round() as usize;
        if run.has_k(k) {
            actions.push(Action::ShowK(Some(k)));
        }
    }
    if run.select() == KSelection::LogKnee {
        log_knee_plot(run, chosen, height, ui);
    } else {
        let points = run
            .sweep()
            .iter()
            .map(|p| [p.k as f64, p.compression, p.reconstruction_error]);
        let marked = chosen.map(|k| k as f64);
        r_and_e_plot(ui, "R and E' per K", "K", height, points, marked);
    }
}

/// Rows the capture band shows before it scrolls.
const BAND_ROWS: usize = 6;
/// The height of one capture's row in the band, in points.
const BAND_ROW: f32 = 22.0;

/// The band panel's height for `captures` open captures: a caption and a row each (one row of
/// 28 points for a single capture, as before several), up to [`BAND_ROWS`].
fn band_height(captures: usize) -> f32 {
    match captures {
        0 | 1 => 64.0,
        n => 36.0 + n.min(BAND_ROWS) as f32 * (BAND_ROW + 4.0),
    }
}

/// Every capture as a strip coloured by class, one row each, labelled with its file name; a
/// part the search has not classified yet (a hierarchical search's chunk still to come) stays
/// grey. Click a segment to play it.
fn band_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    if v.captures.is_empty() {
        return;
    }
    let shown = v.shown;
    ui.horizontal(|ui| {
        ui.label(RichText::new("Capture").strong());
        match shown {
            Some(c) => ui.label(format!(
                "{} in {}{}",
                count(c.segments.len(), "segment"),
                count(c.classes.len(), "class"),
                if c.is_running() { " (best so far)" } else { "" }
            )),
            None => ui.label("no classes yet"),
        };
    });
    if v.captures.len() == 1 {
        band_row_ui(v, 0, 28.0, None, ui, actions);
        return;
    }
    // Names in a column of their own, as wide as the longest (within reason).
    let names: Vec<String> = v.captures.iter().map(Capture::name).collect();
    let font = egui::FontId::proportional(12.0);
    let widest = names
        .iter()
        .map(|n| {
            ui.painter()
                .layout_no_wrap(n.clone(), font.clone(), Color32::WHITE)
                .size()
                .x
        })
        .fold(0.0f32, f32::max)
        .clamp(40.0, 180.0);
    egui::ScrollArea::vertical()
        .id_salt("band rows")
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for (i, name) in names.iter().enumerate() {
                ui.horizontal(|ui| {
                    ui.add_sized(
                        Vec2::new(widest, BAND_ROW),
                        egui::Label::new(RichText::new(name).font(font.clone())).truncate(),
                    );
                    band_row_ui(v, i, BAND_ROW, Some(name), ui, actions);
                });
            }
        });
}

/// One capture's row of the band: its segments in their class colours, the playhead when that
/// capture plays, a hover hint and a click to play the segment under the pointer.
fn band_row_ui(
    v: &View<'_>,
    capture: usize,
    height: f32,
    name: Option<&str>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(cap) = v.captures.get(capture) else {
        return;
    };
    let frames = cap.motion.len_frames().max(1);
    let (rect, response) =
        ui.allocate_exact_size(Vec2::new(ui.available_width(), height), Sense::click());
    let what = name.map_or_else(
        || "capture band".to_string(),
        |n| format!("capture band {n}"),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, what.clone()));
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_gray(70));
    let x_of = |f: usize| rect.left() + rect.width() * f as f32 / frames as f32;
    if let Some(c) = v.shown {
        for s in &c.segments[c.segments_of(capture)] {
            let r = egui::Rect::from_x_y_ranges(
                x_of(s.start_frame)..=x_of(s.end_frame),
                rect.y_range(),
            );
            painter.rect_filled(r, 0.0, class_color32(s.class));
            painter.line_segment(
                [r.left_top(), r.left_bottom()],
                egui::Stroke::new(1.0, Color32::from_black_alpha(120)),
            );
        }
    }
    if let Some(p) = v
        .playback
        .filter(|p| p.source() == PlaySource::Capture && p.capture() == capture)
    {
        let x = x_of(p.frame());
        painter.line_segment(
            [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
            egui::Stroke::new(2.0, Color32::WHITE),
        );
    }
    let at = response
        .hover_pos()
        .map(|pos| (((pos.x - rect.left()) / rect.width()) * frames as f32) as usize);
    if let (Some(c), Some(frame)) = (v.shown, at)
        && let Some(s) = segment_at(c, capture, frame)
    {
        let fps = cap.motion.fps();
        let of = name.map_or_else(String::new, |n| format!("{n} · "));
        let response = response.on_hover_text(format!(
            "{of}class {} · frames {}..{} ({:.1}-{:.1} s)",
            s.class,
            s.start_frame,
            s.end_frame,
            s.start_frame as f64 / fps,
            s.end_frame as f64 / fps
        ));
        if response.clicked() {
            actions.push(play_segment(v, s, format!("class {} segment", s.class)));
        }
    }
}

/// The class gallery: each class's medoid strip and a few other members.
fn gallery_ui(
    v: &View<'_>,
    mut pictures: Option<&mut Pictures>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(c) = v.shown else {
        ui.label("The classes appear here as the search finds them.");
        return;
    };
    if v.captures.is_empty() {
        return;
    }
    let searching = v.run.is_some_and(Run::is_active);
    let title = if c.is_running() || searching {
        format!("Classes (K = {}, best so far)", c.k)
    } else {
        format!("Classes (K = {})", c.k)
    };
    ui.label(RichText::new(title).strong());
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for class in &c.classes {
                ui.horizontal(|ui| {
                    class_heading_ui(v, c, class, ui, actions);
                    class_strips_ui(v, c, class, pictures.as_deref_mut(), ui, actions);
                });
                ui.add_space(4.0);
            }
        });
}

/// A class's swatch, name, size and Play all button.
fn class_heading_ui(
    v: &View<'_>,
    c: &Classification,
    class: &ClassOut,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let secs = c.class_secs(class.id);
    let (swatch, _) = ui.allocate_exact_size(Vec2::new(10.0, 96.0), Sense::hover());
    ui.painter()
        .rect_filled(swatch, 2.0, class_color32(class.id));
    ui.vertical(|ui| {
        ui.set_width(96.0);
        ui.label(RichText::new(format!("Class {}", class.id)).strong());
        let captures = class
            .members
            .iter()
            .map(|&m| c.segments[m].capture)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        let across = match (v.captures.len() > 1, captures) {
            (false, _) => String::new(),
            (true, 1) => "\nin 1 capture".to_string(),
            (true, n) => format!("\nin {n} captures"),
        };
        ui.label(format!(
            "{}\n{secs:.1} s{across}",
            count(class.members.len(), "segment")
        ));
        if ui
            .small_button("Play all")
            .on_hover_text("Play every member of the class in turn")
            .clicked()
        {
            let ranges = class
                .members
                .iter()
                .map(|&m| {
                    let s = c.segments[m];
                    (s.capture, (s.start_frame, s.end_frame))
                })
                .collect();
            actions.push(Action::Play(Playback::list_in(
                ranges,
                match class.members.len() {
                    1 => format!("class {} (its one member)", class.id),
                    n => format!("class {} (all {n} members)", class.id),
                },
            )));
        }
    });
}

/// A class's medoid strip and up to three other members, from whichever captures they are of.
fn class_strips_ui(
    v: &View<'_>,
    c: &Classification,
    class: &ClassOut,
    mut pictures: Option<&mut Pictures>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    // Sizes in steps of 20 px, so resizing the window re-renders strips rarely.
    let room = (ui.available_width() - 3.0 * ui.spacing().item_spacing.x).max(200.0);
    let medoid_width = ((room * 0.4 / 20.0).floor() * 20.0) as u32;
    let member_width = ((room * 0.2 / 20.0).floor() * 20.0) as u32;
    let mut strips = vec![(class.medoid_segment, medoid_width, "medoid")];
    strips.extend(
        c.other_members(class.id, 3)
            .into_iter()
            .map(|m| (m, member_width, "member")),
    );
    for (segment, width, kind) in strips {
        let strip = Strip {
            c,
            class: class.id,
            segment,
            width,
            kind,
        };
        strip_ui(v, &strip, pictures.as_deref_mut(), ui, actions);
    }
}

/// Which strip of the gallery: a segment of a class, at a width, medoid or member.
struct Strip<'a> {
    c: &'a Classification,
    class: usize,
    segment: usize,
    width: u32,
    kind: &'static str,
}

/// One strip: its picture (or a placeholder), click to play, drag onto the timeline.
fn strip_ui(
    v: &View<'_>,
    strip: &Strip<'_>,
    pictures: Option<&mut Pictures>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let &Strip {
        c,
        class,
        segment,
        width,
        kind,
    } = strip;
    let s = c.segments[segment];
    let Some(motion) = v.captures.get(s.capture).map(|c| &c.motion) else {
        return;
    };
    let key = StripKey {
        capture: s.capture,
        start: s.start_frame,
        end: s.end_frame,
        class,
        width,
        height: 96,
    };
    let size = Vec2::new(width as f32, 96.0);
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    // Only strips on screen are rendered (and kept in the cache).
    let texture = if ui.is_rect_visible(rect) {
        pictures.and_then(|p| p.strip(motion, key, kind == "medoid"))
    } else {
        None
    };
    match texture {
        Some(id) => paint_texture(ui, id, rect),
        None => {
            ui.painter().rect_filled(rect, 2.0, Color32::from_gray(60));
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                format!("{kind} {}..{}", s.start_frame, s.end_frame),
                egui::FontId::proportional(12.0),
                class_color32(class),
            );
        }
    }
    let of = v
        .capture_name(s.capture)
        .map_or_else(String::new, |n| format!(" of {n}"));
    let strip_label = format!("class {class} {kind} {}{of}", s.start_frame);
    response
        .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, strip_label.clone()));
    if response.drag_started() {
        response.dnd_set_drag_payload(super::timeline::NewClip(
            crate::authoring::timeline::Clip::of_segment(
                class,
                segment,
                s.start_frame,
                s.end_frame,
            )
            .in_capture(s.capture),
        ));
    }
    let response = response.on_hover_text(format!(
        "class {class} {kind}{of}: frames {}..{} ({:.1} s); click to play, drag onto the \
         timeline to use it",
        s.start_frame,
        s.end_frame,
        (s.end_frame - s.start_frame) as f64 / motion.fps()
    ));
    if response.clicked() {
        actions.push(play_segment(v, &s, format!("class {class} {kind}")));
    }
}

/// Plays a segment in its own capture, titled `what`, the capture (when several are open) and
/// its frames.
fn play_segment(v: &View<'_>, s: &SegmentOut, what: String) -> Action {
    let of = v
        .capture_name(s.capture)
        .map_or_else(String::new, |n| format!(" of {n}"));
    Action::Play(Playback::of_capture(
        s.capture,
        s.start_frame,
        s.end_frame,
        format!("{what}{of}, frames {}..{}", s.start_frame, s.end_frame),
    ))
}

/// Paints a whole texture over `rect`.
fn paint_texture(ui: &egui::Ui, id: egui::TextureId, rect: egui::Rect) {
    ui.painter().image(
        id,
        rect,
        egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
        Color32::WHITE,
    );
}

/// The segment holding a frame of capture `capture` in a classification, if it has one there.
fn segment_at(c: &Classification, capture: usize, frame: usize) -> Option<&SegmentOut> {
    c.segments
        .get(c.segments_of(capture))?
        .iter()
        .find(|s| (s.start_frame..s.end_frame).contains(&frame))
}

/// The 3D viewport: the playing pose on a ground grid, orbit with the mouse, transport below.
fn viewport_ui(
    v: &View<'_>,
    pictures: Option<&mut Pictures>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    if v.captures.is_empty() {
        ui.centered_and_justified(|ui| {
            ui.label("Open captures (File > Open, or drop .bvh files or a folder here)")
        });
        return;
    }
    let on_timeline = v
        .playback
        .is_some_and(|p| p.source() == PlaySource::Timeline);
    // The capture playing (its own motion), or for the timeline the one whose skeleton it has.
    let playing = v.playback.map_or(0, Playback::capture);
    let capture = if on_timeline {
        v.authoring.target(v.captures)
    } else {
        v.captures.get(playing)
    };
    let Some(capture) = capture.or(v.first()) else {
        return;
    };
    let motion = match v.authoring.motion() {
        Some(m) if on_timeline => m.clone(),
        _ => capture.motion.clone(),
    };
    let frame = v
        .playback
        .map_or(0, |p| p.frame())
        .min(motion.len_frames().saturating_sub(1));
    let label = v.playback.map_or("", |p| p.label());
    ui.horizontal(|ui| {
        ui.label(RichText::new("Viewport").strong());
        ui.label(format!("{label} · frame {frame}"));
    });
    let transport_height = 28.0;
    let size = Vec2::new(
        ui.available_width(),
        (ui.available_height() - transport_height).max(80.0),
    );
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    let mut orbit = v.orbit;
    steer(&mut orbit, &response, capture.figure_height, ui);
    let pose = &motion.poses()[frame.min(motion.len_frames().saturating_sub(1))];
    let class = if on_timeline {
        timeline_class_at(v.authoring, frame)
    } else {
        v.shown
            .and_then(|c| segment_at(c, playing, frame))
            .map(|s| s.class)
    };
    let root = pose.translations[0].as_vec3();
    orbit.target = glam::Vec3::new(root.x, capture.floor + 0.5 * capture.figure_height, root.z);
    let scene = pose_scene(capture, motion.skeleton(), pose, class);
    let ppp = ui.ctx().pixels_per_point();
    let (w, h) = (
        (rect.width() * ppp).round().max(1.0) as u32,
        (rect.height() * ppp).round().max(1.0) as u32,
    );
    let camera = orbit.camera(w, h);
    let look = Look {
        background: geometry::srgb(92, 98, 110),
        outline_width: 0.012 * capture.figure_height,
        outline_color: [0.0, 0.0, 0.0, 1.0],
    };
    match pictures.and_then(|p| p.viewport(&scene, &camera, &look, w, h)) {
        Some(id) => paint_texture(ui, id, rect),
        None => {
            ui.painter().rect_filled(rect, 0.0, Color32::from_gray(40));
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no graphics device",
                egui::FontId::proportional(14.0),
                Color32::GRAY,
            );
        }
    }
    if orbit != v.orbit {
        push_first(actions, Action::Orbit(orbit));
    }
    transport_ui(v, capture, motion.fps(), ui, actions);
}

/// Drag to orbit, scroll to come closer or go back.
fn steer(orbit: &mut Orbit, response: &egui::Response, figure_height: f32, ui: &egui::Ui) {
    if response.dragged() {
        let d = response.drag_delta();
        orbit.yaw -= d.x * 0.01;
        orbit.pitch = (orbit.pitch + d.y * 0.01).clamp(-0.2, 1.4);
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            orbit.distance = (orbit.distance * (1.0 - scroll * 0.002))
                .clamp(0.5 * figure_height, 40.0 * figure_height);
        }
    }
}

/// The class of the timeline clip playing at `frame` of the authored motion.
fn timeline_class_at(a: &Authoring, frame: usize) -> Option<usize> {
    let t = a.timeline();
    t.layout_with(a.blends())
        .iter()
        .zip(&t.clips)
        .rev()
        .find(|((start, _), _)| *start <= frame)
        .map(|(_, clip)| clip.class)
}

/// The pose in its class's colour (grey if none) on a ground grid that follows the figure.
fn pose_scene(
    capture: &Capture,
    skeleton: &crate::motion::Skeleton,
    pose: &crate::motion::Pose,
    class: Option<usize>,
) -> Scene {
    let color = class.map_or(geometry::srgb(200, 200, 200), geometry::class_color);
    let root = pose.translations[0].as_vec3();
    let mut scene = Scene::default();
    let radius = geometry::bone_radius(capture.figure_height as f64);
    geometry::add_pose(
        &mut scene,
        skeleton,
        pose,
        (glam::DQuat::IDENTITY, glam::DVec3::ZERO),
        radius,
        color,
    );
    let step = capture.figure_height / 4.0;
    let centre = glam::Vec3::new(
        (root.x / (4.0 * step)).round() * 4.0 * step,
        0.0,
        (root.z / (4.0 * step)).round() * 4.0 * step,
    );
    scene.add_grid(
        centre,
        capture.floor,
        step,
        24,
        geometry::srgb(150, 156, 166),
    );
    scene
}

/// Play or pause, the frame slider, the time, and Whole capture.
fn transport_ui(
    v: &View<'_>,
    capture: &Capture,
    fps: f64,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    ui.horizontal(|ui| {
        let Some(playing) = v.playback else {
            return;
        };
        // The panel edits a copy, and the app takes it in place of the playing one.
        let mut p = playing.clone();
        let label = if p.playing() { "Pause" } else { "Play" };
        if ui.button(label).on_hover_text("Play or pause").clicked() {
            p.set_playing(!p.playing());
        }
        let (start, end) = p.range();
        let mut f = p.frame();
        let slider = ui.add(
            egui::Slider::new(&mut f, start..=end - 1)
                .text("frame")
                .clamping(egui::SliderClamping::Always),
        );
        if slider.changed() {
            p.seek(f);
        }
        ui.label(format!("{:.2} s", f as f64 / fps));
        if p != *playing {
            push_first(actions, Action::Play(p));
        }
        if ui.button("Whole capture").clicked() {
            let i = if playing.source() == PlaySource::Capture {
                playing.capture()
            } else {
                0
            };
            let label = v
                .capture_name(i)
                .map_or_else(|| "whole capture".to_string(), |n| format!("whole {n}"));
            let frames = v
                .captures
                .get(i)
                .map_or(capture.motion.len_frames(), |c| c.motion.len_frames());
            actions.push(Action::Play(Playback::of_capture(i, 0, frames, label)));
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_run_is_plotted_at_a_stride_with_its_first_and_last_generation() {
        let points = |n: usize| -> Vec<[f64; 3]> { (0..n).map(|g| [g as f64, 0.0, 0.0]).collect() };
        assert_eq!(thinned(&points(PLOT_POINTS)), points(PLOT_POINTS));
        for n in [PLOT_POINTS + 1, 1_000_000, 999_999] {
            let t = thinned(&points(n));
            assert!(t.len() <= PLOT_POINTS + 1, "{n}: {}", t.len());
            assert!(t.len() >= PLOT_POINTS / 2, "{n}: {}", t.len());
            assert_eq!(t.first().unwrap()[0], 0.0);
            assert_eq!(t.last().unwrap()[0], (n - 1) as f64);
            assert!(t.windows(2).all(|w| w[0][0] < w[1][0]));
        }
    }
}
