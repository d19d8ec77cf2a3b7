//! The timeline panel: drop classes from the gallery (of any open capture), drag clips to reorder, trim their edges,
//! right-click for delete, duplicate, repeat and the junction's blend; a ruler in seconds and
//! frames with the playhead; zoom with Ctrl + scroll. Every edit is an [`Action::Edit`], so it
//! is one undo step; the panel's own view (selection, loop, zoom) comes back as one
//! [`Action::TimelineView`].

use eframe::egui::{self, Color32, Painter, Pos2, Rect, RichText, Sense, Stroke, Vec2};

use super::app::Authoring;
use super::commands::Action;
use super::panels::{View, class_color32, push_first};
use super::playback::{PlaySource, Playback};
use crate::authoring::timeline::{Clip, Edit, Timeline};
use crate::text::count;

/// A clip dragged from the gallery.
#[derive(Clone, Debug, PartialEq)]
pub struct NewClip(pub Clip);

/// A clip on the timeline being dragged to a new place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MovingClip(pub usize);

/// A trim in progress: which clip, which edge, and its in and out points now.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Trim {
    index: usize,
    start_frame: usize,
    end_frame: usize,
}

const TRACK_HEIGHT: f32 = 44.0;
const RULER_HEIGHT: f32 = 18.0;
const EDGE: f32 = 6.0;

/// The insertion index for a drop at `x` (content coordinates): before the first clip whose
/// middle lies right of it. Drops snap to clip edges this way.
pub fn insertion_index(layout: &[(usize, usize)], zoom: f32, x: f32) -> usize {
    layout
        .iter()
        .position(|&(start, len)| (start as f32 + len as f32 / 2.0) * zoom > x)
        .unwrap_or(layout.len())
}

/// Where the timeline's parts are on screen, its zoom, its frame rate and its painter.
struct Track {
    /// The whole content: ruler and lane.
    rect: Rect,
    ruler: Rect,
    lane: Rect,
    /// Pixels per frame.
    zoom: f32,
    fps: f64,
    painter: Painter,
}

impl Track {
    fn new(rect: Rect, zoom: f32, fps: f64, painter: Painter) -> Self {
        Self {
            rect,
            fps,
            painter,
            ruler: Rect::from_min_size(rect.min, Vec2::new(rect.width(), RULER_HEIGHT)),
            lane: Rect::from_min_size(
                Pos2::new(rect.left(), rect.top() + RULER_HEIGHT),
                Vec2::new(rect.width(), TRACK_HEIGHT),
            ),
            zoom,
        }
    }

    /// The screen x of a frame.
    fn x_of(&self, frame: f32) -> f32 {
        self.rect.left() + frame * self.zoom
    }
}

/// Draws the timeline panel.
pub fn timeline_ui(v: &View<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let a = v.authoring;
    let Some(target) = a.target(v.captures) else {
        return;
    };
    let fps = target.motion.fps();
    let timeline = a.timeline();
    let layout = timeline.layout_with(a.blends());
    let total = timeline.len_frames_with(a.blends());
    let playhead = v
        .playback
        .filter(|p| p.source() == PlaySource::Timeline)
        .map(Playback::frame);
    let mut looping = a.looping();
    header_ui(a, fps, total, playhead, &mut looping, ui, actions);

    let mut selected = a.selected();
    let mut zoom = a.zoom();
    let content_width = (total as f32 * zoom + 240.0).max(ui.available_width());
    let output = egui::ScrollArea::horizontal()
        .id_salt("timeline scroll")
        .show(ui, |ui| {
            let (rect, response) = ui.allocate_exact_size(
                Vec2::new(content_width, RULER_HEIGHT + TRACK_HEIGHT),
                Sense::click(),
            );
            let track = Track::new(rect, zoom, fps, ui.painter_at(rect));
            track
                .painter
                .rect_filled(track.lane, 3.0, Color32::from_gray(45));
            ruler_ui(ui, &track, total, actions);
            clips_ui(ui, &track, v, &mut selected, actions);
            if let Some(frame) = playhead {
                let x = track.x_of(frame as f32);
                track.painter.line_segment(
                    [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
                    Stroke::new(2.0, Color32::WHITE),
                );
            }
            drop_ui(ui, &track, &layout, total, actions);
            if response.clicked() {
                selected = None;
            }
            response.widget_info(|| {
                egui::WidgetInfo::labeled(egui::Role::Group, true, "timeline track")
            });
            response.hovered()
        });
    // Ctrl + scroll zooms the timeline.
    if output.inner {
        let (zoom_delta, command) = ui.input(|i| (i.smooth_scroll_delta.y, i.modifiers.command));
        if command && zoom_delta != 0.0 {
            zoom = (zoom * (1.0 + zoom_delta * 0.003)).clamp(0.2, 20.0);
        }
    }
    if (selected, looping, zoom) != (a.selected(), a.looping(), a.zoom()) {
        push_first(
            actions,
            Action::TimelineView {
                selected,
                looping,
                zoom,
            },
        );
    }
}

/// The row above the track: undo, redo, play, loop, export, clear, the length, a build error.
fn header_ui(
    a: &Authoring,
    fps: f64,
    total: usize,
    playhead: Option<usize>,
    looping: &mut bool,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let timeline = a.timeline();
    let built = a.motion().is_some();
    ui.horizontal(|ui| {
        ui.label(RichText::new("Timeline").strong());
        if ui
            .add_enabled(a.history().can_undo(), egui::Button::new("Undo"))
            .on_hover_text("Ctrl+Z")
            .clicked()
        {
            actions.push(Action::Undo);
        }
        if ui
            .add_enabled(a.history().can_redo(), egui::Button::new("Redo"))
            .on_hover_text("Ctrl+Shift+Z")
            .clicked()
        {
            actions.push(Action::Redo);
        }
        if ui
            .add_enabled(built, egui::Button::new("Play timeline"))
            .clicked()
        {
            actions.push(Action::PlayTimeline(playhead.unwrap_or(0)));
        }
        ui.checkbox(looping, "Loop");
        if ui
            .add_enabled(built, egui::Button::new("Export BVH…"))
            .clicked()
        {
            actions.push(Action::ExportBvhDialog);
        }
        if ui
            .add_enabled(!timeline.clips.is_empty(), egui::Button::new("Clear"))
            .clicked()
        {
            actions.push(Action::Edit(Edit::Clear));
        }
        ui.label(format!(
            "{} · {} · {:.2} s",
            count(timeline.clips.len(), "clip"),
            count(total, "frame"),
            total as f64 / fps
        ));
        if let Some(Err(e)) = a.built() {
            ui.colored_label(Color32::LIGHT_RED, e);
        }
    });
}

/// The ruler: ticks labelled in seconds and frames; click or drag on it to play from there.
fn ruler_ui(ui: &mut egui::Ui, track: &Track, total: usize, actions: &mut Vec<Action>) {
    let (rect, ruler, fps, painter) = (track.rect, track.ruler, track.fps, &track.painter);
    // Ticks at least 60 px apart, on 1, 2 or 5 times a power of ten seconds.
    let px_per_sec = (track.zoom as f64 * fps).max(1e-9);
    let raw = 60.0 / px_per_sec;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step_secs = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let mut t = 0.0;
    while track.x_of((t * fps) as f32) < rect.right() && t.is_finite() {
        let x = track.x_of((t * fps) as f32);
        painter.line_segment(
            [
                Pos2::new(x, ruler.bottom() - 6.0),
                Pos2::new(x, ruler.bottom()),
            ],
            Stroke::new(1.0, Color32::GRAY),
        );
        painter.text(
            Pos2::new(x + 2.0, ruler.top()),
            egui::Align2::LEFT_TOP,
            format!("{} s · {}", fmt_tick(t), (t * fps).round()),
            egui::FontId::proportional(10.0),
            Color32::GRAY,
        );
        t += step_secs;
    }
    let response = ui.interact(ruler, ui.scope_id().with("ruler"), Sense::click_and_drag());
    if (response.clicked() || response.dragged())
        && let Some(pos) = response.interact_pointer_pos()
    {
        let frame = ((pos.x - rect.left()) / track.zoom).round().max(0.0) as usize;
        actions.push(Action::PlayTimeline(frame.min(total.saturating_sub(1))));
    }
}

/// The clips on the lane (or a hint when there are none); `selected` follows a click.
fn clips_ui(
    ui: &mut egui::Ui,
    track: &Track,
    v: &View<'_>,
    selected: &mut Option<usize>,
    actions: &mut Vec<Action>,
) {
    let a = v.authoring;
    let timeline = a.timeline();
    if timeline.clips.is_empty() {
        track.painter.text(
            track.lane.center(),
            egui::Align2::CENTER_CENTER,
            "Drag a class strip from the gallery here",
            egui::FontId::proportional(13.0),
            Color32::GRAY,
        );
    }
    let trim: Option<Trim> = ui.ctx().data(|d| d.get_temp(ui.scope_id().with("trim")));
    let layout = timeline.layout_with(a.blends());
    for (i, (clip, &(start, len))) in timeline.clips.iter().zip(&layout).enumerate() {
        // The blend with the clip before.
        let before = a
            .blends()
            .get(timeline_play_index(timeline, i))
            .copied()
            .unwrap_or(0);
        let placed = Placed {
            index: i,
            start,
            len,
            before,
            capture: v.capture_name(clip.capture),
        };
        if clip_ui(ui, track, clip, &placed, trim, *selected, actions) {
            *selected = Some(i);
        }
    }
}

/// Where a clip is on the timeline: its index, first frame, length, its blend before, and its
/// capture's file name when several are open.
struct Placed {
    index: usize,
    start: usize,
    len: usize,
    before: usize,
    capture: Option<String>,
}

/// One clip: its box, label and menu, dragged to move, with trim handles; true if clicked.
fn clip_ui(
    ui: &mut egui::Ui,
    track: &Track,
    clip: &Clip,
    placed: &Placed,
    trim: Option<Trim>,
    selected: Option<usize>,
    actions: &mut Vec<Action>,
) -> bool {
    let Placed {
        index: i,
        start,
        len,
        before,
        ref capture,
    } = *placed;
    let (start_frame, end_frame) = match trim {
        Some(t) if t.index == i => (t.start_frame, t.end_frame),
        _ => (clip.start_frame, clip.end_frame),
    };
    let shown_len = len as f32
        - (clip.len_frames() as f32 - (end_frame - start_frame) as f32) * clip.repeat as f32;
    let r = Rect::from_min_size(
        Pos2::new(track.x_of(start as f32), track.lane.top() + 4.0),
        Vec2::new((shown_len * track.zoom).max(4.0), TRACK_HEIGHT - 8.0),
    );
    paint_clip(
        &track.painter,
        r,
        (clip, capture.as_deref()),
        i,
        before,
        selected == Some(i),
        track.zoom,
    );
    let of = capture
        .as_deref()
        .map_or_else(String::new, |n| format!(" · {n}"));
    let id = ui.scope_id().with(("clip", i));
    let body = ui
        .interact(r.shrink2(Vec2::new(EDGE, 0.0)), id, Sense::click_and_drag())
        .on_hover_text(format!(
            "class {}{of} · source frames {}..{} · {} · blend before {:.2} s ({}); drag to \
             move, drag an edge to trim, right-click for more",
            clip.class,
            start_frame,
            end_frame,
            count(end_frame - start_frame, "frame"),
            clip.blend_secs,
            count(before, "frame")
        ));
    body.widget_info(|| {
        egui::WidgetInfo::labeled(egui::Role::Button, true, format!("timeline clip {i}"))
    });
    if body.drag_started() {
        body.dnd_set_drag_payload(MovingClip(i));
    }
    if body.double_clicked() {
        actions.push(Action::Play(Playback::of_capture(
            clip.capture,
            clip.start_frame,
            clip.end_frame,
            format!("timeline clip {i} (class {}{of})", clip.class),
        )));
    }
    clip_menu(&body, i, clip, track.fps, actions);
    // Trim handles at both edges, snapped to whole frames.
    for left in [true, false] {
        let rect = if left {
            Rect::from_min_size(r.min, Vec2::new(EDGE, r.height()))
        } else {
            Rect::from_min_size(
                Pos2::new(r.right() - EDGE, r.top()),
                Vec2::new(EDGE, r.height()),
            )
        };
        let edge = Edge {
            id: id.with(left),
            rect,
            left,
        };
        trim_ui(ui, &edge, (i, clip), track.zoom, trim, actions);
    }
    body.clicked()
}

/// A clip's box in its class colour, its selection, its blend and its label (with its capture's
/// name when several are open).
fn paint_clip(
    painter: &Painter,
    r: Rect,
    (clip, capture): (&Clip, Option<&str>),
    i: usize,
    before: usize,
    selected: bool,
    zoom: f32,
) {
    let color = class_color32(clip.class);
    painter.rect_filled(r, 4.0, color.gamma_multiply(0.85));
    if selected {
        painter.rect_stroke(
            r,
            4.0,
            Stroke::new(2.0, Color32::WHITE),
            egui::StrokeKind::Inside,
        );
    }
    // The blend with the clip before shows as a lighter overlap at the left edge.
    if i > 0 && before > 0 {
        let overlap = Rect::from_min_size(r.min, Vec2::new(before as f32 * zoom, r.height()));
        painter.rect_filled(overlap, 4.0, Color32::from_white_alpha(70));
    }
    let repeat = if clip.repeat > 1 {
        format!(" ×{}", clip.repeat)
    } else {
        String::new()
    };
    let text = format!("class {}{repeat}", clip.class);
    match capture {
        Some(name) => {
            painter.text(
                r.left_center() + Vec2::new(6.0, -7.0),
                egui::Align2::LEFT_CENTER,
                text,
                egui::FontId::proportional(12.0),
                Color32::BLACK,
            );
            painter.text(
                r.left_center() + Vec2::new(6.0, 7.0),
                egui::Align2::LEFT_CENTER,
                name,
                egui::FontId::proportional(10.0),
                Color32::from_black_alpha(200),
            );
        }
        None => {
            painter.text(
                r.left_center() + Vec2::new(6.0, 0.0),
                egui::Align2::LEFT_CENTER,
                text,
                egui::FontId::proportional(12.0),
                Color32::BLACK,
            );
        }
    }
}

/// A trim handle: its id, where it is, and whether it is the clip's left edge.
struct Edge {
    id: egui::Id,
    rect: Rect,
    left: bool,
}

/// The trim handle at one edge of a clip: dragging keeps the trim in egui's memory, so the
/// clip shows it; releasing makes it one edit.
fn trim_ui(
    ui: &mut egui::Ui,
    edge: &Edge,
    (i, clip): (usize, &Clip),
    zoom: f32,
    trim: Option<Trim>,
    actions: &mut Vec<Action>,
) {
    let left = edge.left;
    let handle = ui
        .interact(edge.rect, edge.id, Sense::drag())
        .on_hover_cursor(egui::CursorIcon::ResizeHorizontal);
    if handle.dragged() {
        let total_dx = handle.total_drag_delta().map_or(0.0, |d| d.x);
        let frames = (total_dx / zoom).round() as i64;
        let (lo, hi) = clip.segment_range;
        let t = if left {
            let s = (clip.start_frame as i64 + frames).clamp(lo as i64, clip.end_frame as i64 - 1);
            Trim {
                index: i,
                start_frame: s as usize,
                end_frame: clip.end_frame,
            }
        } else {
            let e = (clip.end_frame as i64 + frames).clamp(clip.start_frame as i64 + 1, hi as i64);
            Trim {
                index: i,
                start_frame: clip.start_frame,
                end_frame: e as usize,
            }
        };
        ui.ctx()
            .data_mut(|d| d.insert_temp(ui.scope_id().with("trim"), t));
    }
    if handle.drag_stopped() {
        if let Some(t) = trim.filter(|t| t.index == i) {
            actions.push(Action::Edit(Edit::Trim {
                index: i,
                start_frame: t.start_frame,
                end_frame: t.end_frame,
            }));
        }
        ui.ctx()
            .data_mut(|d| d.remove::<Trim>(ui.scope_id().with("trim")));
    }
}

/// Drops on the lane: a class from the gallery, or a clip moved; the marker shows where.
fn drop_ui(
    ui: &mut egui::Ui,
    track: &Track,
    layout: &[(usize, usize)],
    total: usize,
    actions: &mut Vec<Action>,
) {
    let (rect, lane, zoom, painter) = (track.rect, track.lane, track.zoom, &track.painter);
    let hovering = egui::DragAndDrop::has_payload_of_type::<NewClip>(ui.ctx())
        || egui::DragAndDrop::has_payload_of_type::<MovingClip>(ui.ctx());
    let pointer = ui.ctx().pointer_hover_pos().filter(|p| lane.contains(*p));
    if hovering && let Some(p) = pointer {
        let at = insertion_index(layout, zoom, p.x - rect.left());
        let x = layout
            .get(at)
            .map_or(track.x_of(total as f32), |&(s, _)| track.x_of(s as f32));
        painter.line_segment(
            [Pos2::new(x, lane.top()), Pos2::new(x, lane.bottom())],
            Stroke::new(3.0, Color32::YELLOW),
        );
    }
    // The lane takes the drop wherever the pointer is released over it, clips included
    // (a response's own drop check ignores a rectangle covered by other widgets).
    let released = ui.input(|i| i.pointer.any_released());
    let drop_x = ui
        .ctx()
        .pointer_latest_pos()
        .filter(|p| lane.contains(*p))
        .map(|p| p.x - rect.left());
    if released && let Some(x) = drop_x {
        let at = insertion_index(layout, zoom, x);
        // `take_payload` clears a payload of another type: ask for the type first.
        let ctx = ui.ctx();
        if egui::DragAndDrop::has_payload_of_type::<NewClip>(ctx)
            && let Some(new) = egui::DragAndDrop::take_payload::<NewClip>(ctx)
        {
            actions.push(Action::Edit(Edit::Insert {
                at,
                clip: new.0.clone(),
            }));
        } else if egui::DragAndDrop::has_payload_of_type::<MovingClip>(ctx)
            && let Some(moving) = egui::DragAndDrop::take_payload::<MovingClip>(ctx)
        {
            let to = if moving.0 < at { at - 1 } else { at };
            if to != moving.0 {
                actions.push(Action::Edit(Edit::Move { from: moving.0, to }));
            }
        }
    }
}

/// A tick's time without needless decimals.
fn fmt_tick(t: f64) -> String {
    if (t - t.round()).abs() < 1e-9 {
        format!("{t:.0}")
    } else {
        format!("{t:.1}")
    }
}

/// The play index of clip `i`'s first play (clips before it may repeat).
fn timeline_play_index(t: &Timeline, i: usize) -> usize {
    t.clips[..i].iter().map(|c| c.repeat.max(1)).sum()
}

/// The edit of a field that may be dragged: one drag, one undo step.
fn drag_edit(r: &egui::Response, edit: Edit) -> Action {
    Action::DragEdit {
        edit,
        field: r.id,
        continues: r.dragged() && !r.drag_started(),
    }
}

fn clip_menu(
    response: &egui::Response,
    i: usize,
    clip: &Clip,
    fps: f64,
    actions: &mut Vec<Action>,
) {
    response.context_menu(|ui| {
        if ui.button("Delete").clicked() {
            actions.push(Action::Edit(Edit::Remove(i)));
            ui.close();
        }
        if ui.button("Duplicate").clicked() {
            actions.push(Action::Edit(Edit::Duplicate(i)));
            ui.close();
        }
        ui.horizontal(|ui| {
            let label = ui.label("Repeat");
            let mut times = clip.repeat;
            let r = ui
                .add(egui::DragValue::new(&mut times).range(1..=100).suffix(" ×"))
                .labelled_by(label.id);
            if r.changed() {
                actions.push(drag_edit(&r, Edit::Repeat { index: i, times }));
            }
        });
        if i > 0 {
            ui.horizontal(|ui| {
                let label = ui.label("Blend before");
                let mut secs = clip.blend_secs;
                let r = ui
                    .add(
                        egui::DragValue::new(&mut secs)
                            .range(0.0..=crate::authoring::timeline::MAX_BLEND_SECS)
                            .clamp_existing_to_range(false)
                            .speed(0.01)
                            .suffix(" s"),
                    )
                    .labelled_by(label.id);
                if r.changed() {
                    actions.push(drag_edit(&r, Edit::Blend { index: i, secs }));
                }
            });
        }
        ui.horizontal(|ui| {
            let label = ui.label("In / out");
            let (lo, hi) = clip.segment_range;
            let (mut s, mut e) = (clip.start_frame, clip.end_frame);
            let a = ui
                .add(egui::DragValue::new(&mut s).range(lo..=e.saturating_sub(1)))
                .labelled_by(label.id);
            let b = ui
                .add(egui::DragValue::new(&mut e).range(s + 1..=hi))
                .labelled_by(label.id);
            if a.changed() || b.changed() {
                let edit = Edit::Trim {
                    index: i,
                    start_frame: s,
                    end_frame: e,
                };
                actions.push(drag_edit(if a.changed() { &a } else { &b }, edit));
            }
            ui.label(format!("({:.2} s)", (e - s) as f64 / fps));
        });
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_snap_to_clip_edges() {
        // Clips of 30 and 60 frames at 2 px a frame: middles at 30 px and 120 px.
        let layout = [(0, 30), (30, 60)];
        assert_eq!(insertion_index(&layout, 2.0, 5.0), 0);
        assert_eq!(insertion_index(&layout, 2.0, 31.0), 1);
        assert_eq!(insertion_index(&layout, 2.0, 119.0), 1);
        assert_eq!(insertion_index(&layout, 2.0, 500.0), 2);
        assert_eq!(insertion_index(&[], 2.0, 10.0), 0);
    }
}
