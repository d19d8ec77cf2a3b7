//! Offscreen rendering on whatever adapter the machine has (Mesa's software Vulkan in CI): the
//! strip of a known pose lands where the CPU geometry says it must, in the class colour, with a
//! dark outline; the class sheet has a row per class.

#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::sync::Arc;

use glam::{DQuat, DVec3, Vec3};
use repertoire::motion::{Motion, synth};
use repertoire::render::geometry::{class_color_srgb, strip_scene};
use repertoire::render::gpu::{self, ColorPath, Picture, Renderer, Target};
use repertoire::render::sheet;

fn device() -> (
    eframe::egui_wgpu::wgpu::Device,
    eframe::egui_wgpu::wgpu::Queue,
) {
    gpu::headless_device().expect("a wgpu adapter (install mesa-vulkan-drivers)")
}

/// The synthetic skeleton standing in its rest pose, 10 frames.
fn standing() -> Motion {
    let skeleton = Arc::new(synth::cmu_like_skeleton().unwrap());
    let mut pose = skeleton.rest_pose();
    pose.translations[0] = DVec3::new(40.0, pose.translations[0].y, -7.0);
    pose.rotations[0] = DQuat::from_rotation_y(1.1);
    Motion::new(skeleton, 1.0 / 30.0, vec![pose; 10]).unwrap()
}

fn near(p: [u8; 4], c: [u8; 3], tolerance: i32) -> bool {
    (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tolerance)
}

/// The bounding box of pixels that differ from the background.
fn ink_bounds(p: &Picture, background: [u8; 4]) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for y in 0..p.height {
        for x in 0..p.width {
            let px = p.pixel(x, y);
            if (0..3).any(|i| (px[i] as i32 - background[i] as i32).abs() > 8) {
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
                });
            }
        }
    }
    b
}

/// A device on the GL backend (Mesa's llvmpipe without a GPU), whatever else the machine has.
fn gl_device() -> (
    eframe::egui_wgpu::wgpu::Device,
    eframe::egui_wgpu::wgpu::Queue,
) {
    gpu::headless_device_on(eframe::egui_wgpu::wgpu::Backends::GL)
        .expect("a GL adapter (Mesa's libegl1 and libgl1-mesa-dri)")
}

#[test]
fn a_known_pose_strip_lands_where_its_geometry_says_in_its_class_colour() {
    let (device, queue) = device();
    known_pose_strip(&device, &queue, "known-pose-strip.png");
}

#[test]
fn on_gl_the_strip_is_drawn_the_same_way_through_the_shader_encode() {
    let (device, queue) = gl_device();
    // GL cannot view a texture as sRGB: the renderer takes the other path instead of failing.
    let renderer = Renderer::new(&device).unwrap();
    assert_eq!(renderer.color_path(), ColorPath::ShaderEncode);
    known_pose_strip(&device, &queue, "known-pose-strip-gl.png");
}

/// The checks of a strip of the standing pose, on a device.
fn known_pose_strip(
    device: &eframe::egui_wgpu::wgpu::Device,
    queue: &eframe::egui_wgpu::wgpu::Queue,
    name: &str,
) {
    let (device, queue) = (device.clone(), queue.clone());
    let renderer = Renderer::new(&device).unwrap();
    let motion = standing();
    let (width, height) = (480, 160);
    let class = 2;
    let (target, camera) = sheet::render_strip(
        &renderer,
        &device,
        &queue,
        &motion,
        (0, 10),
        class,
        width,
        height,
    )
    .unwrap();
    let picture = gpu::read_back(&device, &queue, &target).unwrap();
    assert_eq!((picture.width, picture.height), (width, height));
    if let Some(out) = std::env::var_os("REPERTOIRE_SAVE_PICTURES") {
        gpu::save_png(&picture, &std::path::Path::new(&out).join(name)).unwrap();
    }

    // Where the capsules must land: every mesh vertex projected by the same camera.
    let style = sheet::strip_style(width, height);
    let scene = strip_scene(&motion, 0, 10, [1.0, 0.0, 0.0, 1.0], &style);
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for v in &scene.vertices {
        let (x, y, _) = camera
            .to_pixels(Vec3::from_array(v.position), width, height)
            .unwrap();
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    let background = picture.pixel(0, 0);
    let (bx0, by0, bx1, by1) = ink_bounds(&picture, background).expect("nothing drawn");
    // The outline adds a pixel or two around the capsules; nothing else is drawn.
    let slack = 4.0;
    for (got, want) in [(bx0, x0), (by0, y0), (bx1, x1), (by1, y1)] {
        assert!(
            (got as f32 - want).abs() <= slack,
            "ink {:?} against geometry {:?}",
            (bx0, by0, bx1, by1),
            (x0, y0, x1, y1)
        );
    }
    // Five poses side by side: the strip is much wider than tall, and framed with a margin.
    assert!(2 * (bx1 - bx0) > 3 * (by1 - by0));
    assert!(bx0 > 5 && by0 > 3 && bx1 < width - 5 && by1 < height - 3);

    // The last pose is drawn in the full class colour (its lit band), and the outline is dark.
    let color = class_color_srgb(class);
    let lit = picture
        .rgba
        .chunks(4)
        .filter(|p| near([p[0], p[1], p[2], p[3]], color, 4))
        .count();
    assert!(lit > 100, "{lit} pixels in the class colour {color:?}");
    let dark = picture
        .rgba
        .chunks(4)
        .filter(|p| p[0] < 60 && p[1] < 60 && p[2] < 60)
        .count();
    assert!(dark > 100, "{dark} outline pixels");
    // The background is the paper colour.
    assert!(near(background, [239, 237, 231], 3), "{background:?}");
}

/// A hand-made classification of three classes, each a run of 2-second segments.
fn three_classes(capture: &synth::SynthCapture) -> repertoire::report::Classification {
    // A hand-made classification of three classes, each a run of 2-second segments.
    let frames = capture.motion.len_frames();
    let mut segments = Vec::new();
    let mut start = 0;
    while start < frames {
        let end = (start + 60).min(frames);
        segments.push(repertoire::report::SegmentOut {
            capture: 0,
            start_frame: start,
            end_frame: end,
            class: segments.len() % 3,
        });
        start = end;
    }
    let classes = (0..3)
        .map(|id| repertoire::report::ClassOut {
            id,
            medoid_segment: id,
            members: (0..segments.len()).filter(|i| i % 3 == id).collect(),
        })
        .collect();
    repertoire::report::Classification {
        schema: repertoire::report::SCHEMA.into(),
        captures: vec![repertoire::report::CaptureInfo {
            path: "synth".into(),
            frames,
            frame_time_secs: 1.0 / 30.0,
            fingerprint: None,
        }],
        search: Default::default(),
        params: repertoire::report::RunParams::default(),
        k: 3,
        fitness: 1.0,
        compression: 0.5,
        reconstruction_error: 0.5,
        stop_reason: repertoire::report::StopReason::Generations,
        segments,
        classes,
        sweep: Vec::new(),
        history: Vec::new(),
    }
}

#[test]
fn the_class_sheet_has_a_row_per_class_with_its_swatch() {
    let (device, queue) = device();
    let renderer = Renderer::new(&device).unwrap();
    let capture = synth::generate(&synth::SynthParams {
        seed: 2,
        fps: 30.0,
        duration_secs: 30.0,
    })
    .unwrap();
    let c = three_classes(&capture);
    let layout = sheet::SheetLayout {
        medoid_width: 200,
        member_width: 120,
        row_height: 80,
        members: 2,
        gap: 6,
        swatch: 10,
        caption: 20,
    };
    let picture =
        sheet::class_sheet(&renderer, &device, &queue, &[&capture.motion], &c, &layout).unwrap();
    assert_eq!((picture.width, picture.height), layout.size(3));
    for class in 0..3u32 {
        let y = layout.row_y(class as usize) + layout.row_height / 2;
        let swatch = picture.pixel(layout.gap + layout.swatch / 2, y);
        assert!(near(swatch, class_color_srgb(class as usize), 0));
        // Each strip of the row has a figure in it.
        let mut x = layout.gap + layout.swatch + layout.gap;
        for w in [
            layout.medoid_width,
            layout.member_width,
            layout.member_width,
        ] {
            let strip = Picture {
                width: w,
                height: layout.row_height,
                rgba: (0..layout.row_height)
                    .flat_map(|dy| {
                        let row = (layout.row_y(class as usize) + dy) * picture.width;
                        let from = ((row + x) * 4) as usize;
                        picture.rgba[from..from + (w * 4) as usize].to_vec()
                    })
                    .collect(),
            };
            let bounds = ink_bounds(&strip, strip.pixel(0, 0));
            assert!(bounds.is_some(), "class {class}: an empty strip at x = {x}");
            x += w + layout.gap;
        }
    }
    // Each row has a caption in dark ink above its strips, and the captions differ (the class
    // ids and sizes in them differ).
    let caption_band = |class: usize| -> Vec<u8> {
        let top = layout.caption_y(class);
        (top..top + layout.caption)
            .flat_map(|y| (0..picture.width).map(move |x| (x, y)))
            .map(|(x, y)| picture.pixel(x, y)[0])
            .collect()
    };
    for class in 0..3 {
        let band = caption_band(class);
        let inked = band.iter().filter(|&&v| v < 110).count();
        assert!(inked > 150, "class {class}: {inked} caption pixels inked");
    }
    assert_ne!(caption_band(0), caption_band(1));
    assert_ne!(caption_band(1), caption_band(2));
    if let Some(out) = std::env::var_os("REPERTOIRE_SAVE_PICTURES") {
        gpu::save_png(&picture, &std::path::Path::new(&out).join("sheet.png")).unwrap();
    }
    // The PNG round trip keeps the picture.
    let tmp = common::scratch("render-sheet");
    let out = tmp.path().join("sheet.png");
    gpu::save_png(&picture, &out).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (picture.width, picture.height));
    assert_eq!(&buf[..info.buffer_size()], &picture.rgba[..]);
    tmp.close().unwrap();
    let path = renderer.color_path();
    let _ = Target::new(&device, path, 1, 1).unwrap();
    assert!(Target::new(&device, path, 0, 10).is_err());
}

#[test]
fn the_class_sheet_on_gl_matches_the_default_device() {
    let capture = synth::generate(&synth::SynthParams {
        seed: 2,
        fps: 30.0,
        duration_secs: 30.0,
    })
    .unwrap();
    let c = three_classes(&capture);
    let layout = sheet::SheetLayout::default();
    let mut pictures = Vec::new();
    for (device, queue) in [device(), gl_device()] {
        let renderer = Renderer::new(&device).unwrap();
        pictures.push(
            sheet::class_sheet(&renderer, &device, &queue, &[&capture.motion], &c, &layout)
                .unwrap(),
        );
    }
    let (default, gl) = (&pictures[0], &pictures[1]);
    if let Some(out) = std::env::var_os("REPERTOIRE_SAVE_PICTURES") {
        gpu::save_png(gl, &std::path::Path::new(&out).join("sheet-gl.png")).unwrap();
        gpu::save_png(
            default,
            &std::path::Path::new(&out).join("sheet-default.png"),
        )
        .unwrap();
    }
    assert_eq!((gl.width, gl.height), (default.width, default.height));
    // The same figures in the same places: the shader's encode differs from the hardware's only
    // where edges blend (and the two rasterisers round edges apart), so compare 8 x 8 blocks.
    let block_mean = |p: &Picture, bx: u32, by: u32| {
        let mut sum = [0u32; 3];
        for y in by * 8..by * 8 + 8 {
            for x in bx * 8..bx * 8 + 8 {
                let px = p.pixel(x, y);
                (0..3).for_each(|i| sum[i] += u32::from(px[i]));
            }
        }
        sum.map(|v| v as f64 / 64.0)
    };
    let mut worst = 0.0f64;
    for by in 0..gl.height / 8 {
        for bx in 0..gl.width / 8 {
            let (a, b) = (block_mean(default, bx, by), block_mean(gl, bx, by));
            worst = (0..3).fold(worst, |w, i| w.max((a[i] - b[i]).abs()));
        }
    }
    let inked = ink_bounds(gl, gl.pixel(0, 0)).expect("an empty sheet on GL");
    assert!(inked.2 > gl.width / 2, "{inked:?}");
    // A figure missing or misplaced, or colours left unencoded, moves some blocks by far more.
    assert!(
        worst < 32.0,
        "8 x 8 blocks differ by up to {worst:.1} levels"
    );
}

/// Runs `repertoire ARGS --out OUT`, which must succeed, and gives the PNG's width and height.
fn sheet_size(args: &[&std::ffi::OsStr], out: &std::path::Path) -> (u32, u32) {
    let run = common::run(common::bin().args(args).arg("--out").arg(out));
    assert!(run.status.success());
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(out).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn the_sheet_command_renders_a_saved_classification() {
    let tmp = common::scratch("render-sheet-cli");
    let dir = tmp.path().to_path_buf();
    let capture = synth::generate(&synth::SynthParams {
        seed: 6,
        fps: 30.0,
        duration_secs: 24.0,
    })
    .unwrap();
    let bvh_path = dir.join("c.bvh");
    repertoire::motion::bvh::save(&capture.motion, &bvh_path).unwrap();
    let bin = env!("CARGO_BIN_EXE_repertoire");
    let json = dir.join("c.json");
    let status = std::process::Command::new(bin)
        .arg("classify")
        .arg(&bvh_path)
        .args(["--k", "3", "--generations", "5", "--quiet", "--json"])
        .arg(&json)
        .status()
        .unwrap();
    assert!(status.success());
    let out = dir.join("sheet.png");
    let mut args: Vec<&std::ffi::OsStr> = vec!["sheet".as_ref(), bvh_path.as_os_str()];
    args.extend(["--result".as_ref(), json.as_os_str()]);
    assert_eq!(
        sheet_size(&args, &out),
        sheet::SheetLayout::default().size(3)
    );

    // A classification of another capture is refused, naming both files.
    let other = dir.join("other.bvh");
    let shorter = Motion::new(
        capture.motion.skeleton().clone(),
        capture.motion.frame_time_secs(),
        capture.motion.poses()[..300].to_vec(),
    )
    .unwrap();
    repertoire::motion::bvh::save(&shorter, &other).unwrap();
    let refused = std::process::Command::new(bin)
        .arg("sheet")
        .arg(&other)
        .arg("--result")
        .arg(&json)
        .arg("--out")
        .arg(dir.join("no.png"))
        .output()
        .unwrap();
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("c.json") && stderr.contains("other.bvh"),
        "{stderr}"
    );
    assert!(!dir.join("no.png").exists());
    tmp.close().unwrap();
}

#[test]
fn the_sheet_of_several_captures_finds_them_through_the_result() {
    let tmp = common::scratch("render-sheet-two");
    let dir = tmp.path().to_path_buf();
    let bin = env!("CARGO_BIN_EXE_repertoire");
    let mut paths = Vec::new();
    for (name, seed, secs) in [("a", 7, 24.0), ("b", 8, 40.0)] {
        let capture = synth::generate(&synth::SynthParams {
            seed,
            fps: 30.0,
            duration_secs: secs,
        })
        .unwrap();
        let p = dir.join(format!("{name}.bvh"));
        repertoire::motion::bvh::save(&capture.motion, &p).unwrap();
        paths.push(p);
    }
    let json = dir.join("ab.json");
    let status = std::process::Command::new(bin)
        .arg("classify")
        .args(&paths)
        .args(["--k", "4", "--generations", "20", "--quiet", "--json"])
        .arg(&json)
        .status()
        .unwrap();
    assert!(status.success());
    let c = repertoire::report::Classification::load(&json).unwrap();
    // Some class's medoid lies in the second, longer capture, past the first one's end: drawn
    // from the wrong capture, its frames would not exist.
    assert!(c.classes.iter().any(|cl| {
        let m = c.segments[cl.medoid_segment];
        m.capture == 1 && m.end_frame > c.captures[0].frames
    }));
    let out = dir.join("sheet.png");
    assert_eq!(
        sheet_size(
            &["sheet".as_ref(), "--result".as_ref(), json.as_os_str()],
            &out
        ),
        sheet::SheetLayout::default().size(c.classes.len())
    );
    // Naming one capture for a result of two is refused.
    let refused = std::process::Command::new(bin)
        .arg("sheet")
        .arg(&paths[0])
        .arg("--result")
        .arg(&json)
        .arg("--out")
        .arg(dir.join("no.png"))
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("leave out the capture"));
}

/// A skeleton of `joints` joints, each hanging from the root, `frames` frames of small turns.
fn wide_capture(joints: usize, frames: usize) -> String {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Yrotation Xrotation\n",
    );
    for i in 0..joints {
        text.push_str(&format!(
            "JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd Site\n\
             {{\nOFFSET 0 1 0\n}}\n}}\n"
        ));
    }
    text.push_str(&format!(
        "}}\nMOTION\nFrames: {frames}\nFrame Time: 0.0333333\n"
    ));
    for f in 0..frames {
        let row: Vec<String> = (0..6 + 3 * joints)
            .map(|j| ((f * 7 + j) % 30).to_string())
            .collect();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    text
}

#[test]
fn a_strip_too_big_for_the_device_is_an_error_not_a_panic() {
    // 6,000 joints make a strip whose vertices outgrow a 256 MiB buffer, the largest lavapipe
    // allows; wgpu panics on such a buffer if it is made, so the renderer must refuse first.
    let tmp = common::scratch("render-wide");
    let path = tmp.path().join("wide.bvh");
    std::fs::write(&path, wide_capture(6000, 60)).unwrap();
    let motion = repertoire::motion::bvh::load(&path).unwrap().motion;
    let (device, queue) = device();
    let renderer = Renderer::new(&device).unwrap();
    let largest = device.limits().max_buffer_size;
    let style = sheet::strip_style(480, 160);
    let scene = strip_scene(&motion, 0, 60, [1.0, 0.0, 0.0, 1.0], &style);
    let bytes = std::mem::size_of_val(scene.vertices.as_slice()) as u64;
    if bytes <= largest {
        common::skipped(
            "a_strip_too_big_for_the_device_is_an_error_not_a_panic",
            &format!("this device's buffers hold {largest} bytes, more than the strip's {bytes}"),
        );
        return;
    }
    let e = sheet::render_strip(&renderer, &device, &queue, &motion, (0, 60), 0, 480, 160)
        .err()
        .expect("an oversized strip was drawn");
    assert!(e.to_string().contains("largest buffer"), "{e}");
}
