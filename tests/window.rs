//! The real window under a display (Xvfb in CI): `repertoire --screenshot` opens the app on a
//! capture, waits for generations to arrive, writes a PNG of the window and exits. The picture
//! must show the capture band and the gallery in the class colours.
//!
//! Needs `DISPLAY` (and a Vulkan or GL driver): ignored by a plain `cargo test`, run by
//! `.ci/test`, which starts Xvfb.

#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::PathBuf;
use std::process::Command;

use repertoire::render::geometry::class_color_srgb;

#[test]
#[ignore = "needs a display: run by .ci/test under Xvfb"]
fn screenshot_shows_the_classes_in_the_real_window() {
    let stdout = screenshot_checked("window", &[]);
    assert!(stdout.contains("graphics: "), "{stdout}");
}

/// A machine with GL alone (no Vulkan driver, as on many VMs and older GPUs): the window, its
/// strips and its screenshot work through the GL path.
#[test]
#[ignore = "needs a display: run by .ci/test under Xvfb"]
fn on_gl_alone_the_window_runs_and_shows_the_classes() {
    let stdout = screenshot_checked(
        "window-gl",
        &[
            ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ("WGPU_BACKEND", "gl"),
        ],
    );
    assert!(stdout.contains("graphics: gl on"), "{stdout}");
    assert!(stdout.contains("ShaderEncode"), "{stdout}");
}

/// Runs `repertoire --screenshot` with `env` set, checks the picture, returns stdout.
fn screenshot_checked(name: &str, env: &[(&str, &str)]) -> String {
    assert!(
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some(),
        "no DISPLAY: start Xvfb (see .ci/test)"
    );
    let tmp = common::scratch(name);
    let dir = tmp.path().to_path_buf();
    let path = common::synthetic_capture(dir.join("window.bvh"), 4);
    let out: PathBuf = dir.join("shot.png");
    let output = Command::new(env!("CARGO_BIN_EXE_repertoire"))
        .arg("--screenshot")
        .arg(&out)
        .args(["--after-generations", "40"])
        .arg(&path)
        .env("REPERTOIRE_CONFIG_DIR", dir.join("config"))
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "exit {:?}\nstdout: {stdout}\nstderr: {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("wrote"), "{stdout}");

    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut rgba = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut rgba).unwrap();
    assert_eq!((info.width, info.height), (1280, 800));
    let bytes_per_pixel = info.line_size / info.width as usize;
    let pixel = |x: u32, y: u32| {
        let i = y as usize * info.line_size + x as usize * bytes_per_pixel;
        [rgba[i], rgba[i + 1], rgba[i + 2]]
    };
    let near = |p: [u8; 3], c: [u8; 3]| (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= 6);
    // The capture band runs along the bottom of the window in the class colours: however far
    // the search got by the time of the shot, at least two classes, across most of the width.
    let palette: Vec<[u8; 3]> = (0..20).map(class_color_srgb).collect();
    let band_y = (740..800)
        .max_by_key(|&y| {
            (0..info.width)
                .filter(|&x| palette.iter().any(|&c| near(pixel(x, y), c)))
                .count()
        })
        .unwrap();
    let mut seen = std::collections::BTreeSet::new();
    let mut coloured = 0;
    for x in 0..info.width {
        if let Some(c) = palette.iter().position(|&c| near(pixel(x, band_y), c)) {
            seen.insert(c);
            coloured += 1;
        }
    }
    assert!(
        coloured > 700,
        "only {coloured} band pixels in class colours"
    );
    assert!(seen.len() >= 2, "the band shows classes {seen:?}");
    // The gallery shows strips on paper above the band.
    let paper = (0..info.height - 100)
        .flat_map(|y| (0..info.width).map(move |x| (x, y)))
        .filter(|&(x, y)| near(pixel(x, y), [240, 237, 231]))
        .count();
    assert!(paper > 20_000, "only {paper} pixels of strip paper");
    tmp.close().unwrap();
    stdout
}

/// A screenshot that cannot be written is an error: a non-zero exit naming the file.
#[test]
#[ignore = "needs a display: run by .ci/test under Xvfb"]
fn a_screenshot_that_cannot_be_written_exits_non_zero() {
    let tmp = common::scratch("window-unwritable");
    let dir = tmp.path().to_path_buf();
    let path = common::synthetic_capture(dir.join("window.bvh"), 4);
    let out = dir.join("no-such-folder").join("shot.png");
    let output = Command::new(env!("CARGO_BIN_EXE_repertoire"))
        .arg("--screenshot")
        .arg(&out)
        .args(["--after-generations", "2"])
        .arg(&path)
        .env("REPERTOIRE_CONFIG_DIR", dir.join("config"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "exit 0; stderr: {stderr}");
    assert!(
        stderr.contains("writing the screenshot") && stderr.contains("shot.png"),
        "{stderr}"
    );
    assert!(!out.exists());
    tmp.close().unwrap();
}

/// Two captures given on the command line: the real window runs them to the end and shows a
/// band row per capture, each in the class colours, each its own.
#[test]
#[ignore = "needs a display: run by .ci/test under Xvfb"]
fn two_captures_show_a_band_row_each_in_the_real_window() {
    assert!(
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some(),
        "no DISPLAY: start Xvfb (see .ci/test)"
    );
    let tmp = common::scratch("window-two");
    let dir = tmp.path().to_path_buf();
    let a = common::synthetic_capture(dir.join("a.bvh"), 4);
    let b = common::synthetic_capture(dir.join("b.bvh"), 8);
    // A short search, so that the shot waits for its end.
    let config = dir.join("config");
    let run = repertoire::run::RunSettings {
        generations: 30,
        population: 30,
        elites: 3,
        ..Default::default()
    };
    repertoire::ui::settings::save(
        &config,
        &repertoire::ui::settings::Persisted {
            recent: Vec::new(),
            run,
        },
    )
    .unwrap();
    let out: PathBuf = dir.join("shot.png");
    let output = Command::new(env!("CARGO_BIN_EXE_repertoire"))
        .arg("--screenshot")
        .arg(&out)
        .args(["--after-generations", "1000000"])
        .args([&a, &b])
        .env("REPERTOIRE_CONFIG_DIR", &config)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "exit {:?}\nstdout: {stdout}\nstderr: {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut rgba = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut rgba).unwrap();
    let bytes_per_pixel = info.line_size / info.width as usize;
    let pixel = |x: u32, y: u32| {
        let i = y as usize * info.line_size + x as usize * bytes_per_pixel;
        [rgba[i], rgba[i + 1], rgba[i + 2]]
    };
    let near = |p: [u8; 3], c: [u8; 3]| (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= 6);
    let palette: Vec<[u8; 3]> = (0..20).map(class_color_srgb).collect();
    // The class of each pixel of a row of the window, where it is one.
    let classes = |y: u32| -> Vec<Option<usize>> {
        (0..info.width)
            .map(|x| palette.iter().position(|&c| near(pixel(x, y), c)))
            .collect()
    };
    // Rows of the bottom 100 pixels coloured across most of the width: the band's rows.
    let rows: Vec<u32> = (info.height - 100..info.height)
        .filter(|&y| classes(y).iter().filter(|c| c.is_some()).count() > 600)
        .collect();
    let (Some(&top), Some(&bottom)) = (rows.first(), rows.last()) else {
        panic!("no band row in class colours");
    };
    assert!(
        bottom - top >= 15,
        "one band row only (y {top} to {bottom})"
    );
    let (first, second) = (classes(top), classes(bottom));
    for row in [&first, &second] {
        let seen: std::collections::BTreeSet<usize> = row.iter().flatten().copied().collect();
        assert!(seen.len() >= 2, "a band row shows classes {seen:?}");
    }
    let differ = first.iter().zip(&second).filter(|(p, q)| p != q).count();
    assert!(
        differ > 100,
        "the two rows are the same picture ({differ} pixels differ)"
    );
    tmp.close().unwrap();
}
