//! The app driven through egui_kittest: Run starts the worker and its events fill the gallery,
//! band and plots; Stop stops it; a bad file dropped on the window shows its error and keeps the
//! capture open; recent files survive a restart; with wgpu the gallery shows rendered strips.

#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use repertoire::motion::bvh;
use repertoire::ui::app::{Action, ReApp, RunStatus, Startup};

/// A 30 s synthetic capture written as BVH.
fn capture(dir: &Path) -> PathBuf {
    common::synthetic_capture(dir.join("short.bvh"), 5)
}

fn startup(dir: &Path, capture: PathBuf) -> Startup {
    Startup {
        captures: vec![capture],
        screenshot: None,
        after_generations: 0,
        autorun: false,
        config_dir: Some(dir.join("config")),
    }
}

/// Steps the harness until `done` holds, failing after a minute.
fn step_until(harness: &mut Harness<'_, ReApp>, what: &str, done: impl Fn(&ReApp) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !done(harness.state()) {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn headless(startup: Startup) -> Harness<'static, ReApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(
            |ui, app: &mut ReApp| app.frame(ui),
            ReApp::headless(startup),
        )
}

#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn run_fills_gallery_and_plots_and_stop_stops_it() {
    let tmp = common::scratch("app-run");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut harness = headless(startup(&dir, path.clone()));
    step_until(&mut harness, "the capture", |a| a.capture().is_some());
    harness.state_mut().settings_mut().k = Some(3);
    harness.state_mut().settings_mut().generations = 100_000;
    harness.state_mut().settings_mut().patience = 0;
    harness.state_mut().settings_mut().population = 30;
    harness.state_mut().settings_mut().elites = 3;
    harness.run_steps(2);

    harness.get_by_label("Run").click();
    harness.step();
    assert!(
        harness.state().run().is_some(),
        "Run did not start a worker"
    );
    step_until(&mut harness, "generations and a best", |a| {
        let r = a.run().unwrap();
        r.history().len() >= 20 && r.live().is_some()
    });
    harness.run_steps(2);
    // The gallery lists every class of the live best, and the band's caption counts them.
    let live = harness.state().run().unwrap().live().cloned().unwrap();
    assert_eq!(live.k, 3);
    for class in 0..3 {
        harness.get_by_label(&format!("Class {class}"));
    }
    harness.get_by_label_contains("segments in 3 classes");
    harness.get_by_label("Fitness per generation (K = 3)");
    let history = harness.state().run().unwrap().history().to_vec();
    assert!(
        history
            .windows(2)
            .all(|w| w[1][0] > w[0][0] && w[1][1] >= w[0][1])
    );

    harness.get_by_label("Stop").click();
    step_until(&mut harness, "the stop", |a| {
        *a.run().unwrap().status() == RunStatus::Stopped
    });
    let run = harness.state().run().unwrap();
    let result = run.result().cloned().unwrap();
    assert_eq!(result.k, 3);
    assert!(!harness.state().has_worker());
    // The result is at least as good as every best shown while running.
    assert!(result.fitness >= live.fitness);
    harness.run_steps(2);
    harness.get_by_label("Stopped: showing the best so far");
    drop(harness);
    tmp.close().unwrap();
}

#[test]
fn a_bad_file_dropped_on_the_window_shows_its_error_and_keeps_the_capture() {
    let tmp = common::scratch("app-bad");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut harness = headless(startup(&dir, path.clone()));
    step_until(&mut harness, "the capture", |a| a.capture().is_some());
    let frames = harness.state().capture().unwrap().motion.len_frames();

    let text = std::fs::read_to_string(&path).unwrap();
    let broken = text.replacen("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation", 1);
    assert_ne!(broken, text);
    let bad = dir.join("broken.bvh");
    std::fs::write(&bad, broken).unwrap();
    harness
        .input_mut()
        .dropped_files
        .push(Arc::new(Dropped(bad.clone())));
    step_until(&mut harness, "the error", |a| {
        !a.is_loading() && a.message().is_some()
    });
    let message = harness.state().message().cloned().unwrap();
    assert!(message.error);
    assert!(message.text.contains("broken.bvh"), "{}", message.text);
    // The file and the line where it went wrong (the first joint's CHANNELS, line 9).
    assert!(message.text.contains("broken.bvh:9:"), "{}", message.text);
    let kept = harness.state().capture().unwrap();
    assert_eq!(kept.path, path);
    assert_eq!(kept.motion.len_frames(), frames);
    harness.run_steps(2);
    harness.get_by_label_contains("broken.bvh");
    harness.get_by_label("Dismiss").click();
    harness.run_steps(2);
    assert!(harness.state().message().is_none());
    drop(harness);
    tmp.close().unwrap();
}

#[test]
fn recent_files_survive_a_restart() {
    let tmp = common::scratch("app-recent");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let other = dir.join("other.bvh");
    std::fs::copy(&path, &other).unwrap();
    {
        let mut harness = headless(startup(&dir, path.clone()));
        step_until(&mut harness, "the capture", |a| a.capture().is_some());
        harness.state_mut().queue(Action::Open(vec![other.clone()]));
        step_until(&mut harness, "the second capture", |a| {
            a.capture().is_some_and(|c| c.path == other)
        });
    }
    // A new app with the same config folder remembers both, the last opened first.
    let harness = headless(startup(&dir, path.clone()));
    let recent: Vec<String> = harness
        .state()
        .persisted()
        .recent
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(recent, ["other.bvh", "short.bvh"]);
    drop(harness);
    tmp.close().unwrap();
}

#[test]
fn with_wgpu_the_gallery_shows_rendered_strips() {
    let tmp = common::scratch("app-wgpu");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut s = startup(&dir, path);
    s.autorun = true;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ReApp::new(cc, s);
            app.settings_mut().k = Some(4);
            app.settings_mut().generations = 30;
            app.settings_mut().population = 20;
            app.settings_mut().elites = 2;
            app
        });
    assert!(
        harness.state().pictures().is_some(),
        "no wgpu device in the harness"
    );
    step_until(&mut harness, "the run's end", |a| {
        a.run().is_some_and(|r| *r.status() == RunStatus::Finished)
    });
    step_until(&mut harness, "the strips", |a| {
        a.pictures().is_some_and(|p| p.idle())
    });
    harness.run_steps(2);
    // No strip was refused by the device, and no GPU error reached the banner.
    assert_eq!(harness.state().pictures().unwrap().failed_strips(), 0);
    assert!(harness.state().message().is_none_or(|m| !m.error));
    // Inside each class's medoid strip (not the band, not a placeholder): paper and a figure
    // in the class colour.
    let paper = [239, 237, 231];
    let near = |p: [u8; 4], c: [u8; 3]| (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= 6);
    for class in 0..4 {
        let label = format!("class {class} medoid ");
        harness.get_by_label_contains(&label).scroll_to_me();
        harness.run_steps(2);
        step_until(&mut harness, "the strips in view", |a| {
            a.pictures().is_some_and(|p| p.idle())
        });
        harness.run_steps(2);
        let image = harness.render().unwrap();
        let scale = image.width() as f32 / 1280.0;
        let colour = repertoire::render::geometry::class_color_srgb(class);
        let strip = harness.get_by_label_contains(&label).rect();
        let (mut on_paper, mut in_colour, mut total) = (0, 0, 0);
        for y in (strip.top() * scale) as u32..(strip.bottom() * scale) as u32 {
            for x in (strip.left() * scale) as u32..(strip.right() * scale) as u32 {
                let p = image.get_pixel(x, y).0;
                total += 1;
                on_paper += usize::from(near(p, paper));
                in_colour += usize::from(near(p, colour));
            }
        }
        assert!(
            on_paper * 2 > total,
            "class {class}: {on_paper} of {total} strip pixels are paper"
        );
        assert!(
            in_colour > 50,
            "class {class}: {in_colour} pixels of its colour in its strip"
        );
    }
    drop(harness);
    tmp.close().unwrap();
}

/// Drags from one point to another the way a person does: press, move past the drag threshold,
/// move to the target, release.
fn drag(harness: &mut Harness<'_, ReApp>, from: egui::Pos2, to: egui::Pos2) {
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for k in 1..=6 {
        let t = k as f32 / 6.0;
        harness.hover_at(from + (to - from) * t);
        harness.step();
    }
    harness.drop_at(to);
    harness.step();
    harness.step();
}

fn timeline_classes(app: &ReApp) -> Vec<usize> {
    app.authoring()
        .timeline()
        .clips
        .iter()
        .map(|c| c.class)
        .collect()
}

#[test]
fn classes_drag_onto_the_timeline_reorder_undo_export_and_save_as_a_project() {
    let tmp = common::scratch("app-author");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut s = startup(&dir, path.clone());
    s.autorun = true;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(|ui, app: &mut ReApp| app.frame(ui), {
            let mut app = ReApp::headless(s);
            app.settings_mut().k = Some(3);
            app.settings_mut().generations = 30;
            app.settings_mut().population = 20;
            app.settings_mut().elites = 2;
            app
        });
    step_until(&mut harness, "the run's end", |a| {
        a.run().is_some_and(|r| *r.status() == RunStatus::Finished)
    });
    harness.run_steps(3);
    let result = harness.state().shown().cloned().unwrap();
    let medoid = |class: usize| result.classes[class].medoid_segment;

    // Drop class 0's medoid strip onto the empty timeline.
    let track = harness.get_by_label("timeline track").rect();
    let strip0 = harness
        .get_by_label_contains("class 0 medoid")
        .rect()
        .center();
    drag(&mut harness, strip0, track.center());
    assert_eq!(timeline_classes(harness.state()), [0]);
    assert_eq!(
        harness.state().authoring().timeline().clips[0].segment,
        medoid(0)
    );

    // Class 1 dropped at the far left goes before it; where it is dropped is where it goes.
    let strip1 = harness
        .get_by_label_contains("class 1 medoid")
        .rect()
        .center();
    drag(
        &mut harness,
        strip1,
        track.left_center() + egui::vec2(3.0, 8.0),
    );
    assert_eq!(timeline_classes(harness.state()), [1, 0]);

    // Drag the second clip in front of the first.
    harness.run_steps(2);
    let second = harness.get_by_label("timeline clip 1").rect().center();
    drag(
        &mut harness,
        second,
        track.left_center() + egui::vec2(3.0, 8.0),
    );
    assert_eq!(timeline_classes(harness.state()), [0, 1]);

    // Undo and redo from the keyboard.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.step();
    assert_eq!(timeline_classes(harness.state()), [1, 0]);
    harness.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    harness.step();
    assert_eq!(timeline_classes(harness.state()), [0, 1]);

    // Play it, export it, save the project.
    harness.get_by_label("Play timeline").click();
    harness.step();
    assert_eq!(
        harness.state().playback().unwrap().source(),
        repertoire::ui::app::PlaySource::Timeline
    );
    // Nothing is written over the open capture: not the export, nor any other save.
    let before = std::fs::read(&path).unwrap();
    let over = dir.join(".").join(path.file_name().unwrap());
    for action in [
        Action::ExportBvh(over.clone()),
        Action::SaveProject(over.clone()),
        Action::SaveResult(over.clone()),
        Action::ExportSheet(over.clone()),
    ] {
        harness.state_mut().queue(action);
        harness.step();
        let message = harness.state().message().cloned().unwrap();
        assert!(message.error, "{}", message.text);
        assert!(
            message.text.contains("it is the open capture"),
            "{}",
            message.text
        );
        assert_eq!(std::fs::read(&path).unwrap(), before);
    }
    let out = dir.join("authored.bvh");
    harness.state_mut().queue(Action::ExportBvh(out.clone()));
    harness.step();
    let exported = bvh::load(&out).unwrap().motion;
    let built = harness.state().authoring().motion().unwrap().clone();
    assert_eq!(exported.len_frames(), built.len_frames());
    let project = dir.join("session.repertoire.json");
    harness
        .state_mut()
        .queue(Action::SaveProject(project.clone()));
    harness.step();
    let timeline = harness.state().authoring().timeline().clone();
    drop(harness);

    // Opening the project restores the classes and the timeline without running the GA.
    let mut again = headless(startup(&dir, project.clone()));
    step_until(&mut again, "the project", |a| {
        a.capture().is_some() && a.run().is_some()
    });
    again.run_steps(2);
    let app = again.state();
    assert_eq!(*app.authoring().timeline(), timeline);
    let run = app.run().unwrap();
    assert!(!app.has_worker());
    assert_eq!(run.result().unwrap().segments, result.segments);
    again.get_by_label("Class 2");
    // Its search did not happen in this session: no "Finished in 0.0 s".
    again.get_by_label("Loaded from the project");
    assert!(again.query_by_label_contains("Finished in").is_none());
    drop(again);

    // A project whose capture is gone says so and keeps the app as it was.
    std::fs::remove_file(&path).unwrap();
    let mut missing = headless(startup(&dir, project));
    step_until(&mut missing, "the message", |a| a.message().is_some());
    let text = missing.state().message().cloned().unwrap().text;
    assert!(
        text.contains("short.bvh") && text.contains("cannot be found"),
        "{text}"
    );
    assert!(missing.state().capture().is_none());
    drop(missing);
    tmp.close().unwrap();
}

/// Without a native file dialog (no portal, no zenity) the app's own opens instead: a capture
/// opened from its folder listing, the classification saved and the class sheet exported
/// through its prefilled path, and Cancel writes nothing.
#[test]
fn without_a_native_dialog_the_apps_own_opens_saves_and_exports() {
    let tmp = common::scratch("app-path-dialog");
    let dir = tmp.path().to_path_buf();
    let first = capture(&dir);
    std::fs::create_dir(dir.join("other")).unwrap();
    let second = common::synthetic_capture(dir.join("other").join("second.bvh"), 7);
    let s = startup(&dir, first);
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ReApp::new(cc, s);
            app.use_app_dialogs();
            app.settings_mut().k = Some(3);
            app.settings_mut().generations = 20;
            app.settings_mut().population = 20;
            app.settings_mut().elites = 2;
            app
        });
    step_until(&mut harness, "the capture", |a| a.capture().is_some());

    // Open: the dialog starts in the capture's folder; go into `other/`, pick the file.
    harness.state_mut().queue(Action::OpenDialog);
    harness.run_steps(2);
    let shown = harness.state().path_dialog().unwrap().path().to_string();
    assert_eq!(PathBuf::from(&shown), dir.join(""), "{shown}");
    harness.get_by_label("other/").click();
    harness.run_steps(2);
    harness.get_by_label("second.bvh").click();
    harness.run_steps(2);
    harness.get_by_label("Open").click();
    harness.run_steps(2);
    assert!(
        harness.state().path_dialog().is_none(),
        "{:?}",
        harness.state().path_dialog().map(|d| d.path())
    );
    step_until(&mut harness, "the second capture", |a| {
        a.capture().is_some_and(|c| c.path == second)
    });

    harness.get_by_label("Run").click();
    step_until(&mut harness, "the run's end", |a| {
        a.run().is_some_and(|r| *r.status() == RunStatus::Finished)
    });

    // Save: prefilled beside the capture.
    harness.state_mut().queue(Action::SaveResultDialog);
    harness.run_steps(2);
    let json = dir.join("other").join("second-classes.json");
    assert_eq!(
        PathBuf::from(harness.state().path_dialog().unwrap().path()),
        json
    );
    harness.get_by_label("Save").click();
    step_until(&mut harness, "the saved result", |_| json.exists());
    let saved = repertoire::report::Classification::load(&json).unwrap();
    assert_eq!(saved.k, 3);
    // The capture beside it is recorded relative to it, and found again.
    let text = std::fs::read_to_string(&json).unwrap();
    assert!(text.contains("\"path\": \"second.bvh\""), "{text}");
    assert_eq!(saved.capture_paths(), std::slice::from_ref(&second));

    // Export: the class sheet, a row per class.
    harness.state_mut().queue(Action::ExportSheetDialog);
    harness.run_steps(2);
    harness.get_by_label("Export").click();
    let png = dir.join("other").join("second-classes.png");
    step_until(&mut harness, "the sheet", |_| png.exists());
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!(
        (info.width, info.height),
        repertoire::render::sheet::SheetLayout::default().size(3)
    );

    // Cancel closes it and writes nothing.
    harness.state_mut().queue(Action::ExportBvhDialog);
    harness.run_steps(2);
    assert!(harness.state().path_dialog().is_some());
    harness.get_by_label("Cancel").click();
    harness.run_steps(2);
    assert!(harness.state().path_dialog().is_none());
    assert!(!dir.join("other").join("second-authored.bvh").exists());
    drop(harness);
    tmp.close().unwrap();
}

/// A tooltip stays inside the window, even for the rightmost strip and the end of the band.
#[test]
fn tooltips_stay_inside_the_window() {
    let tmp = common::scratch("app-tooltips");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut s = startup(&dir, path);
    s.autorun = true;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1000.0, 700.0))
        .build_ui_state(|ui, app: &mut ReApp| app.frame(ui), ReApp::headless(s));
    harness.state_mut().settings_mut().k = Some(3);
    harness.state_mut().settings_mut().generations = 10;
    step_until(&mut harness, "the run's end", |a| {
        a.run().is_some_and(|r| *r.status() == RunStatus::Finished)
    });
    harness.run_steps(2);
    let window = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1000.0, 700.0));
    let rightmost = harness
        .query_all_by_label_contains("class 0 member ")
        .map(|n| n.rect())
        .max_by(|a, b| a.right().total_cmp(&b.right()))
        .unwrap();
    let band_end = harness
        .get_by_label_contains("segments in 3 classes")
        .rect();
    for at in [
        rightmost.right_center() - egui::vec2(2.0, 0.0),
        egui::pos2(995.0, band_end.bottom() + 20.0),
    ] {
        harness.hover_at(at);
        harness.run_steps(8);
        std::thread::sleep(Duration::from_millis(600));
        harness.run_steps(4);
        let tips: Vec<egui::Rect> = harness
            .query_all_by_label_contains("frames ")
            .map(|n| n.rect())
            .filter(|r| r.width() > 0.0 && !r.contains(at))
            .collect();
        assert!(!tips.is_empty(), "no tooltip at {at:?}");
        for tip in tips {
            assert!(
                window.contains_rect(tip),
                "a tooltip at {tip:?} leaves the window {window:?}"
            );
        }
    }
    drop(harness);
    tmp.close().unwrap();
}

/// Dragging a clip's Repeat field through several values is one undo step.
#[test]
fn one_drag_of_the_repeat_field_is_one_undo_step() {
    let tmp = common::scratch("app-drag-undo");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let mut harness = headless(startup(&dir, path));
    step_until(&mut harness, "the capture", |a| a.capture().is_some());
    harness.state_mut().queue(Action::Edit(
        repertoire::authoring::timeline::Edit::Insert {
            at: 0,
            clip: repertoire::authoring::timeline::Clip::of_segment(0, 0, 0, 60),
        },
    ));
    harness.run_steps(3);
    harness.get_by_label("timeline clip 0").click_secondary();
    harness.run_steps(3);
    let field = harness
        .query_all_by_label("Repeat")
        .map(|n| n.rect())
        .max_by(|a, b| a.width().total_cmp(&b.width()))
        .unwrap();
    let from = field.center();
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for k in 1..=10 {
        harness.hover_at(from + egui::vec2(6.0 * k as f32, 0.0));
        harness.step();
    }
    harness.drop_at(from + egui::vec2(60.0, 0.0));
    harness.run_steps(2);
    let repeat = |h: &Harness<'_, ReApp>| h.state().authoring().timeline().clips[0].repeat;
    let dragged = repeat(&harness);
    assert!(dragged > 2, "the drag reached {dragged}");
    harness.state_mut().queue(Action::Undo);
    harness.run_steps(2);
    assert_eq!(repeat(&harness), 1, "one undo takes the whole drag back");
    harness.state_mut().queue(Action::Redo);
    harness.run_steps(2);
    assert_eq!(repeat(&harness), dragged);
    drop(harness);
    tmp.close().unwrap();
}

/// A classification of `captures` (each 900 frames at 30 fps) made by hand, as the search of
/// several captures would make it: 60-frame segments, capture by capture, in 3 classes that
/// each have members in every capture; class 1's medoid is in the second capture.
fn two_capture_classification(captures: &[PathBuf]) -> repertoire::report::Classification {
    use repertoire::report::{
        CaptureInfo, ClassOut, Classification, RunParams, SCHEMA, SegmentOut, StopReason,
    };
    let mut segments = Vec::new();
    for capture in 0..captures.len() {
        for i in 0..15 {
            segments.push(SegmentOut {
                capture,
                start_frame: i * 60,
                end_frame: i * 60 + 60,
                class: i % 3,
            });
        }
    }
    let classes = (0..3)
        .map(|id| {
            let members: Vec<usize> = (0..segments.len())
                .filter(|&i| segments[i].class == id)
                .collect();
            let medoid_segment = if id == 1 {
                *members.iter().find(|&&m| segments[m].capture == 1).unwrap()
            } else {
                members[0]
            };
            ClassOut {
                id,
                medoid_segment,
                members,
            }
        })
        .collect();
    Classification {
        schema: SCHEMA.into(),
        captures: captures
            .iter()
            .map(|p| CaptureInfo {
                path: p.display().to_string(),
                frames: 900,
                frame_time_secs: 1.0 / 30.0,
                fingerprint: None,
            })
            .collect(),
        search: Default::default(),
        params: RunParams::default(),
        k: 3,
        fitness: 1.0,
        compression: 0.5,
        reconstruction_error: 0.1,
        stop_reason: StopReason::Generations,
        segments,
        classes,
        sweep: Vec::new(),
        history: Vec::new(),
    }
}

/// A folder dropped on the window opens its captures together, leaving out (and naming) one
/// whose skeleton differs; a project of two captures shows one band row per capture and classes
/// with members in both; strips of both go onto the timeline, whose export joins them, and the
/// project keeps both captures.
#[test]
fn two_captures_open_together_and_a_timeline_joins_clips_of_both() {
    let tmp = common::scratch("app-two");
    let dir = tmp.path().to_path_buf();
    let folder = dir.join("takes");
    std::fs::create_dir(&folder).unwrap();
    let a = common::synthetic_capture(folder.join("a.bvh"), 5);
    let b = common::synthetic_capture(folder.join("b.bvh"), 9);
    // A third take with a joint named otherwise: not the same skeleton.
    let text = std::fs::read_to_string(&a).unwrap();
    let odd = text.replacen("JOINT LeftUpLeg", "JOINT LeftThigh", 1);
    assert_ne!(odd, text);
    std::fs::write(folder.join("odd.bvh"), odd).unwrap();

    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(
            |ui, app: &mut ReApp| app.frame(ui),
            ReApp::headless(startup(&dir, a.clone())),
        );
    step_until(&mut harness, "the first capture", |a| a.capture().is_some());
    harness
        .input_mut()
        .dropped_files
        .push(Arc::new(Dropped(folder.clone())));
    step_until(&mut harness, "the folder's captures", |a| {
        a.captures().len() == 2 && !a.is_loading()
    });
    let app = harness.state();
    let paths: Vec<&Path> = app.captures().iter().map(|c| c.path.as_path()).collect();
    assert_eq!(paths, [a.as_path(), b.as_path()]);
    let message = app.message().cloned().unwrap();
    assert!(message.warning && !message.error, "{message:?}");
    for word in ["odd.bvh", "a.bvh", "'LeftUpLeg'", "'LeftThigh'"] {
        assert!(message.text.contains(word), "{word}: {}", message.text);
    }
    harness.run_steps(2);
    harness.get_by_label_contains("a.bvh + 1 more");
    harness.get_by_label("capture band a.bvh");
    harness.get_by_label("capture band b.bvh");

    // A project of both captures with their classes (made by hand here: the search of several
    // captures is tested in tests/engine.rs).
    let project = dir.join("two.repertoire.json");
    let c = two_capture_classification(&[a.clone(), b.clone()]);
    repertoire::authoring::project::Project::new(
        vec![a.clone(), b.clone()],
        Default::default(),
        Some(c.clone()),
        Default::default(),
    )
    .save(&project)
    .unwrap();
    harness
        .state_mut()
        .queue(Action::OpenProject(project.clone()));
    step_until(&mut harness, "the project", |a| {
        a.run().is_some() && !a.is_loading()
    });
    harness.run_steps(3);
    let shown = harness.state().shown().cloned().unwrap();
    assert_eq!(shown.segments, c.segments);
    // Every class has members in both captures, and says so.
    for class in 0..3 {
        let of: std::collections::BTreeSet<usize> = shown.classes[class]
            .members
            .iter()
            .map(|&m| shown.segments[m].capture)
            .collect();
        assert_eq!(of.len(), 2, "class {class}");
    }
    assert_eq!(
        harness.query_all_by_label_contains("in 2 captures").count(),
        3
    );
    // Class 1's medoid is of the second capture: its strip says so.
    harness.get_by_label("class 1 medoid 60 of b.bvh");
    let member_label = harness
        .query_all_by_label_contains("class 0 member ")
        .filter_map(|n| n.accesskit_node().label())
        .find(|l| l.ends_with("of b.bvh"))
        .unwrap();
    let member_of_b = harness.get_by_label(&member_label).rect().center();

    // Clicking it plays it from its own capture.
    harness.get_by_label(&member_label).click();
    harness.run_steps(2);
    let playing = harness.state().playback().unwrap().clone();
    assert_eq!(playing.capture(), 1);
    assert!(playing.label().contains("of b.bvh"), "{}", playing.label());

    // Class 0's medoid (of a.bvh), then class 1's (of b.bvh), then a member of class 0 of
    // b.bvh, onto the timeline.
    let track = harness.get_by_label("timeline track").rect();
    let medoid0 = harness
        .get_by_label_contains("class 0 medoid")
        .rect()
        .center();
    drag(&mut harness, medoid0, track.center());
    let medoid1 = harness
        .get_by_label_contains("class 1 medoid")
        .rect()
        .center();
    drag(
        &mut harness,
        medoid1,
        track.right_center() - egui::vec2(20.0, 0.0),
    );
    drag(
        &mut harness,
        member_of_b,
        track.right_center() - egui::vec2(20.0, 0.0),
    );
    let clips = harness.state().authoring().timeline().clips.clone();
    let of: Vec<(usize, usize)> = clips.iter().map(|c| (c.class, c.capture)).collect();
    assert_eq!(of, [(0, 0), (1, 1), (0, 1)]);
    harness.run_steps(2);
    harness.get_by_label_contains("3 clips");

    // The export has a's skeleton and ends on b's frames.
    let out = dir.join("joined.bvh");
    harness.state_mut().queue(Action::ExportBvh(out.clone()));
    harness.step();
    let message = harness.state().message().cloned().unwrap();
    assert!(!message.error, "{}", message.text);
    let exported = bvh::load(&out).unwrap().motion;
    let built = harness.state().authoring().motion().unwrap().clone();
    assert_eq!(exported.len_frames(), built.len_frames());
    let source_a = bvh::load(&a).unwrap().motion;
    let source_b = bvh::load(&b).unwrap().motion;
    assert_eq!(exported.skeleton(), source_a.skeleton());
    let last = exported.poses().last().unwrap();
    let from_b = &source_b.poses()[clips[2].end_frame - 1];
    for j in 1..last.rotations.len() {
        let angle = repertoire::motion::rotation::rotation_angle_between(
            last.rotations[j],
            from_b.rotations[j],
        );
        assert!(angle < 1e-3, "joint {j} is {angle} rad off b.bvh's pose");
    }

    // The project keeps both captures and the clips' captures.
    let saved = dir.join("joined.repertoire.json");
    harness
        .state_mut()
        .queue(Action::SaveProject(saved.clone()));
    harness.step();
    drop(harness);
    let back = repertoire::authoring::project::Project::load(&saved).unwrap();
    assert_eq!(back.captures.len(), 2);
    assert_eq!(back.timeline.clips, clips);
    let mut again = headless(startup(&dir, saved));
    step_until(&mut again, "the saved project", |a| {
        a.captures().len() == 2 && a.run().is_some()
    });
    assert_eq!(again.state().authoring().timeline().clips, clips);
    drop(again);

    // b.bvh changes skeleton: the project opens a.bvh alone and says why it restores nothing.
    let text = std::fs::read_to_string(&b).unwrap();
    std::fs::write(&b, text.replacen("JOINT LeftUpLeg", "JOINT LeftThigh", 1)).unwrap();
    let mut changed = headless(startup(&dir, dir.join("joined.repertoire.json")));
    step_until(&mut changed, "the message", |a| {
        !a.is_loading() && a.message().is_some_and(|m| m.error)
    });
    let text = changed.state().message().cloned().unwrap().text;
    assert!(
        text.starts_with("1 of the project's 2 captures opened") && text.contains("b.bvh"),
        "{text}"
    );
    assert_eq!(changed.state().captures().len(), 1);
    assert!(changed.state().run().is_none());
    assert!(changed.state().authoring().timeline().clips.is_empty());
    drop(changed);
    tmp.close().unwrap();
}

/// Two captures classified together: the search goes chunk by chunk (the band fills a capture
/// at a time), then merges; the classes span both captures, and a timeline of clips of both
/// exports. A second run stopped during a chunk ends within moments and keeps its best so far.
#[test]
fn two_captures_run_chunk_by_chunk_into_classes_of_both() {
    let tmp = common::scratch("app-two-run");
    let dir = tmp.path().to_path_buf();
    let a = common::synthetic_capture(dir.join("a.bvh"), 5);
    let b = common::synthetic_capture(dir.join("b.bvh"), 9);
    let mut s = startup(&dir, a.clone());
    s.captures.push(b.clone());
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(|ui, app: &mut ReApp| app.frame(ui), ReApp::headless(s));
    step_until(&mut harness, "both captures", |a| a.captures().len() == 2);
    {
        let settings = harness.state_mut().settings_mut();
        settings.k = Some(3);
        settings.generations = 30;
        settings.population = 20;
        settings.elites = 2;
    }
    harness.run_steps(2);
    harness.get_by_label("Run").click();
    harness.step();
    // While the second chunk runs, the classes of the first show, over the first capture only.
    let (mut chunk_label, mut partial) = (false, false);
    let deadline = Instant::now() + Duration::from_secs(120);
    while harness.state().run().is_some_and(|r| r.is_active()) {
        assert!(
            Instant::now() < deadline,
            "timed out waiting for the run's end"
        );
        harness.step();
        chunk_label |= harness.query_by_label("Chunk 2 of 2").is_some();
        if let Some(c) = harness.state().shown()
            && c.is_running()
            && !c.segments.is_empty()
            && c.segments.iter().all(|s| s.capture == 0)
        {
            partial = true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(chunk_label, "the progress never said \"Chunk 2 of 2\"");
    assert!(partial, "no best so far of the first chunk alone was shown");
    let run = harness.state().run().unwrap();
    assert_eq!(*run.status(), RunStatus::Finished, "{:?}", run.status());
    let result = run.result().cloned().unwrap();
    assert_eq!(result.captures.len(), 2);
    assert_eq!(result.check_segments(), Ok(()));
    assert_eq!(
        result.search.path,
        repertoire::report::SearchPath::Hierarchical
    );
    let spanning = result
        .classes
        .iter()
        .filter(|class| {
            let of: std::collections::BTreeSet<usize> = class
                .members
                .iter()
                .map(|&m| result.segments[m].capture)
                .collect();
            of.len() == 2
        })
        .count();
    assert!(spanning >= 1, "no class has members in both captures");
    harness.run_steps(3);
    assert!(harness.query_all_by_label_contains("in 2 captures").count() >= 1);

    // A clip of each capture onto the timeline, exported and read back.
    let shown = harness.state().shown().cloned().unwrap();
    let label_of = |capture: &str| {
        harness
            .query_all_by_label_contains(" medoid ")
            .chain(harness.query_all_by_label_contains(" member "))
            .filter_map(|n| n.accesskit_node().label())
            .find(|l| l.ends_with(capture))
            .unwrap()
    };
    let (of_a, of_b) = (label_of("of a.bvh"), label_of("of b.bvh"));
    let track = harness.get_by_label("timeline track").rect();
    for label in [&of_a, &of_b] {
        let from = harness.get_by_label(label).rect().center();
        drag(
            &mut harness,
            from,
            track.right_center() - egui::vec2(20.0, 0.0),
        );
    }
    let clips = harness.state().authoring().timeline().clips.clone();
    let captures: Vec<usize> = clips.iter().map(|c| c.capture).collect();
    assert_eq!(captures, [0, 1]);
    for clip in &clips {
        let s = shown.segments[clip.segment];
        assert_eq!((s.capture, s.start_frame), (clip.capture, clip.start_frame));
    }
    let out = dir.join("ab.bvh");
    harness.state_mut().queue(Action::ExportBvh(out.clone()));
    harness.step();
    let exported = bvh::load(&out).unwrap().motion;
    assert_eq!(
        exported.len_frames(),
        harness.state().authoring().motion().unwrap().len_frames()
    );

    // Stop during the first chunk: the run ends at once and keeps its best so far. (K is the
    // merge's choice here: a K given is more than a chunk stopped in its first K may have.)
    {
        let settings = harness.state_mut().settings_mut();
        settings.k = None;
        settings.k_range = Some((2, 4));
        settings.generations = 100_000;
        settings.patience = 0;
    }
    harness.run_steps(2);
    harness.get_by_label("Run").click();
    step_until(&mut harness, "generations of the first chunk", |a| {
        a.run()
            .is_some_and(|r| r.is_active() && r.generations_seen() >= 20)
    });
    harness.run_steps(2);
    harness.get_by_label("Chunk 1 of 2");
    let asked = Instant::now();
    harness.get_by_label("Stop").click();
    step_until(&mut harness, "the stop", |a| {
        a.run().is_some_and(|r| !r.is_active())
    });
    let took = asked.elapsed();
    println!("stop to stopped: {:.0} ms", took.as_secs_f64() * 1e3);
    assert!(took < Duration::from_secs(1), "the stop took {took:?}");
    let run = harness.state().run().unwrap();
    assert_eq!(*run.status(), RunStatus::Stopped);
    // The first chunk's classes, marked stopped; the second capture has none yet, and its row
    // of the band stays grey.
    let kept = harness.state().shown().cloned().unwrap();
    assert_eq!(kept.stop_reason, repertoire::report::StopReason::Stopped);
    assert!(!kept.segments.is_empty());
    assert!(kept.segments.iter().all(|s| s.capture == 0));
    println!(
        "kept: {} segments of {} capture(s), K = {}",
        kept.segments.len(),
        kept.captures.len(),
        kept.k
    );
    harness.run_steps(2);
    harness.get_by_label("Stopped: showing the best so far");

    // With K given, a stop in the first chunk (which has fewer classes yet) is a stop too,
    // never a failure: the run keeps what it has.
    harness.state_mut().settings_mut().k = Some(3);
    harness.run_steps(2);
    harness.get_by_label("Run").click();
    step_until(&mut harness, "generations of the first chunk", |a| {
        a.run()
            .is_some_and(|r| r.is_active() && r.generations_seen() >= 20)
    });
    harness.get_by_label("Stop").click();
    step_until(&mut harness, "the stop", |a| {
        a.run().is_some_and(|r| !r.is_active())
    });
    let run = harness.state().run().unwrap();
    assert_eq!(
        *run.status(),
        RunStatus::Stopped,
        "{:?}",
        harness.state().message()
    );
    if let Some(c) = run.result() {
        assert_eq!(c.stop_reason, repertoire::report::StopReason::Stopped);
    }
    assert!(harness.state().message().is_none_or(|m| !m.error));
    drop(harness);
    tmp.close().unwrap();
}

/// Stop during the merge of a hierarchical search (three 4-minute captures, twelve chunks: a merge
/// that takes longer than a second here) ends the run within a second all the same, keeping the
/// merge's best so far, marked stopped.
#[test]
fn a_stop_during_the_merge_ends_within_a_second() {
    let tmp = common::scratch("app-merge-stop");
    let dir = tmp.path().to_path_buf();
    let captures: Vec<PathBuf> = [5u64, 9, 11]
        .iter()
        .enumerate()
        .map(|(i, &seed)| {
            let c = repertoire::motion::synth::generate(&repertoire::motion::synth::SynthParams {
                seed,
                fps: 30.0,
                duration_secs: 240.0,
            })
            .unwrap();
            let path = dir.join(format!("take{i}.bvh"));
            bvh::save(&c.motion, &path).unwrap();
            path
        })
        .collect();
    let mut s = startup(&dir, captures[0].clone());
    s.captures = captures;
    let mut harness = headless(s);
    step_until(&mut harness, "the captures", |a| a.captures().len() == 3);
    harness.state_mut().settings_mut().generations = 20;
    harness.state_mut().queue(Action::Run);
    let deadline = Instant::now() + Duration::from_secs(240);
    while harness
        .state()
        .run()
        .is_none_or(|r| r.stage() != Some(repertoire::worker::Stage::Merge))
    {
        assert!(Instant::now() < deadline, "timed out waiting for the merge");
        assert!(
            harness.state().run().is_none_or(|r| r.is_active()),
            "the run ended before its merge"
        );
        harness.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    let asked = Instant::now();
    harness.state_mut().queue(Action::Stop);
    step_until(&mut harness, "the stop", |a| {
        a.run().is_some_and(|r| !r.is_active())
    });
    let took = asked.elapsed();
    println!(
        "stop in the merge to stopped: {:.0} ms",
        took.as_secs_f64() * 1e3
    );
    assert!(took < Duration::from_secs(1), "the stop took {took:?}");
    // Stopped with the best so far; or, where the merge is quicker than the stop's grace, its
    // end (the merge does not stop midway).
    let run = harness.state().run().unwrap();
    let kept = run.result().cloned().unwrap();
    match run.status() {
        RunStatus::Stopped => {
            assert_eq!(kept.stop_reason, repertoire::report::StopReason::Stopped)
        }
        RunStatus::Finished => assert!(!kept.is_running()),
        other => panic!("{other:?}"),
    }
    assert_eq!(kept.check_classes(), Ok(()));
    assert!(!harness.state().has_worker());
    drop(harness);
    tmp.close().unwrap();
}

/// The class sheet of a classification of two captures exports, each strip from its own capture.
#[test]
fn the_class_sheet_of_two_captures_exports() {
    let tmp = common::scratch("app-two-sheet");
    let dir = tmp.path().to_path_buf();
    let a = common::synthetic_capture(dir.join("a.bvh"), 5);
    let b = common::synthetic_capture(dir.join("b.bvh"), 9);
    let project = dir.join("two.repertoire.json");
    repertoire::authoring::project::Project::new(
        vec![a.clone(), b.clone()],
        Default::default(),
        Some(two_capture_classification(&[a, b])),
        Default::default(),
    )
    .save(&project)
    .unwrap();
    let s = startup(&dir, project);
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| ReApp::new(cc, s));
    step_until(&mut harness, "the project", |a| {
        a.captures().len() == 2 && a.run().is_some()
    });
    let png = dir.join("two-classes.png");
    harness.state_mut().queue(Action::ExportSheet(png.clone()));
    harness.run_steps(2);
    let message = harness.state().message().cloned().unwrap();
    assert!(!message.error, "{}", message.text);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!(
        (info.width, info.height),
        repertoire::render::sheet::SheetLayout::default().size(3)
    );
    drop(harness);
    tmp.close().unwrap();
}

#[test]
fn a_corrupt_settings_file_is_said_after_the_captures_open() {
    let tmp = common::scratch("app-bad-settings");
    let dir = tmp.path();
    let config = dir.join("config");
    std::fs::create_dir_all(&config).unwrap();
    std::fs::write(config.join("settings.json"), "not json {{{").unwrap();
    let mut harness = headless(startup(dir, capture(dir)));
    step_until(&mut harness, "the capture", |a| {
        !a.is_loading() && a.capture().is_some()
    });
    // Opening the capture, which has nothing to report, must not clear what the settings said.
    let message = harness.state().message().cloned().unwrap();
    assert!(message.error);
    assert!(
        message.text.contains("settings.json") && message.text.contains("defaults are used"),
        "{}",
        message.text
    );
    // Nothing is lost: the unreadable file is kept beside the new one.
    assert!(config.join("settings.json.bad").exists());
    drop(harness);
    tmp.close().unwrap();
}

#[test]
fn the_parameters_panel_shows_settings_as_they_are_without_clamping_them() {
    let tmp = common::scratch("app-wide-settings");
    let dir = tmp.path();
    // Settings a command-line run allows but that lie outside what the panel's fields once
    // allowed: drawing the panel must not change them.
    let mut saved = repertoire::ui::settings::Persisted::default();
    saved.run.k = Some(300);
    saved.run.population = 10_000;
    saved.run.elites = 20;
    saved.run.generations = 200_000;
    saved.run.analysis_fps = 300.0;
    saved.run.cut_every_secs = Some(0.05);
    saved.run.context_secs = Some(8.0);
    saved.run.refine_secs = Some(7.0);
    saved.run.omega = 0.005;
    saved.run.check().unwrap();
    repertoire::ui::settings::save(&dir.join("config"), &saved).unwrap();
    let mut harness = headless(startup(dir, capture(dir)));
    step_until(&mut harness, "the capture", |a| {
        !a.is_loading() && a.capture().is_some()
    });
    harness.run_steps(5);
    assert!(harness.state().message().is_none_or(|m| !m.error));
    // The panel is drawn: its fields are there.
    harness.get_by_label("Population");
    assert_eq!(harness.state().persisted().run, saved.run);

    // What the user enters stays within the bounds, by any means: an accessibility tool's value
    // (the way a screen reader sets one) past either end of the population's bounds of 2 to
    // 100,000 is brought to that end.
    harness.get_by_label("Population").set_value_accesskit(0.0);
    harness.run_steps(2);
    assert_eq!(harness.state().persisted().run.population, 2);
    // The elites (20) stay fewer than the population.
    assert_eq!(harness.state().persisted().run.elites, 1);
    harness.get_by_label("Population").set_value_accesskit(1e9);
    harness.run_steps(2);
    assert_eq!(harness.state().persisted().run.population, 100_000);
    drop(harness);
    tmp.close().unwrap();
}

/// Whether the last frame told the window `command`.
fn told(harness: &Harness<'_, ReApp>, command: &egui::ViewportCommand) -> bool {
    harness
        .output()
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .is_some_and(|v| v.commands.contains(command))
}

/// Asks the window to close, as its close button does.
fn close_window(harness: &mut Harness<'_, ReApp>) {
    harness
        .input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    harness.step();
}

#[test]
fn work_not_saved_is_asked_about_before_other_captures_or_quitting_drop_it() {
    use repertoire::authoring::timeline::{Clip, Edit};
    use repertoire::ui::app::Question;
    let tmp = common::scratch("app-unsaved");
    let dir = tmp.path().to_path_buf();
    let path = capture(&dir);
    let other = dir.join("other.bvh");
    std::fs::copy(&path, &other).unwrap();
    let mut harness = headless(startup(&dir, path.clone()));
    step_until(&mut harness, "the capture", |a| a.capture().is_some());
    // Nothing made yet: a close goes ahead.
    assert_eq!(harness.state().unsaved(), None);
    close_window(&mut harness);
    assert!(harness.state().question().is_none());
    assert!(!told(&harness, &egui::ViewportCommand::CancelClose));

    let clip = Clip::of_segment(0, 0, 0, 60);
    harness
        .state_mut()
        .queue(Action::Edit(Edit::Insert { at: 0, clip }));
    harness.step();
    assert_eq!(
        harness.state().unsaved().as_deref(),
        Some("the timeline (1 clip)")
    );
    // Other captures wait for an answer; Cancel keeps the open ones and the timeline.
    harness.state_mut().queue(Action::Open(vec![other.clone()]));
    step_until(&mut harness, "the question", |a| a.question().is_some());
    assert!(matches!(
        harness.state().question(),
        Some((Question::Open(..), _))
    ));
    harness.run_steps(2);
    harness.get_by_label("Open other.bvh?");
    harness.get_by_label("Cancel").click();
    harness.run_steps(2);
    assert!(harness.state().question().is_none());
    assert_eq!(harness.state().capture().unwrap().path, path);
    assert_eq!(harness.state().authoring().timeline().clips.len(), 1);

    // The close button is held back, and asked about.
    close_window(&mut harness);
    assert!(told(&harness, &egui::ViewportCommand::CancelClose));
    assert!(matches!(
        harness.state().question(),
        Some((Question::Quit, _))
    ));
    harness.run_steps(2);
    harness.get_by_label_contains("The timeline (1 clip) is not saved, and would be lost");
    harness.get_by_label("Cancel").click();
    harness.run_steps(2);
    assert!(harness.state().question().is_none());

    // Saved in a project, the timeline is not asked about; changed again, it is.
    let project = dir.join("s.repertoire.json");
    harness
        .state_mut()
        .queue(Action::SaveProject(project.clone()));
    harness.step();
    assert_eq!(harness.state().unsaved(), None);
    harness.state_mut().queue(Action::Edit(Edit::Duplicate(0)));
    harness.step();
    assert!(harness.state().unsaved().is_some());

    // Reopening the project asks too; a file dropped meanwhile is not taken, and the answer
    // restores the project's own timeline.
    harness
        .state_mut()
        .queue(Action::OpenProject(project.clone()));
    step_until(&mut harness, "the question", |a| a.question().is_some());
    harness
        .input_mut()
        .dropped_files
        .push(Arc::new(Dropped(other.clone())));
    harness.run_steps(3);
    assert!(matches!(
        harness.state().question(),
        Some((Question::Open(_, Some(_)), _))
    ));
    harness.get_by_label("Open without saving").click();
    step_until(&mut harness, "the project", |a| {
        a.question().is_none() && !a.is_loading()
    });
    harness.run_steps(2);
    assert_eq!(harness.state().capture().unwrap().path, path);
    assert_eq!(harness.state().authoring().timeline().clips.len(), 1);
    assert_eq!(harness.state().unsaved(), None);
    harness.state_mut().queue(Action::Edit(Edit::Duplicate(0)));
    harness.step();
    assert!(harness.state().unsaved().is_some());

    // Open without saving opens; the timeline goes with the old captures.
    harness.state_mut().queue(Action::Open(vec![other.clone()]));
    step_until(&mut harness, "the question", |a| a.question().is_some());
    harness.run_steps(2);
    harness.get_by_label("Open without saving").click();
    step_until(&mut harness, "the other capture", |a| {
        a.capture().is_some_and(|c| c.path == other)
    });
    assert!(harness.state().authoring().timeline().clips.is_empty());

    // Quit without saving closes, and is not asked again.
    let clip = Clip::of_segment(0, 0, 0, 60);
    harness
        .state_mut()
        .queue(Action::Edit(Edit::Insert { at: 0, clip }));
    harness.step();
    close_window(&mut harness);
    harness.run_steps(2);
    harness.get_by_label("Quit without saving").click();
    harness.step();
    assert!(told(&harness, &egui::ViewportCommand::Close));
    close_window(&mut harness);
    assert!(!told(&harness, &egui::ViewportCommand::CancelClose));
    drop(harness);
    tmp.close().unwrap();
}
