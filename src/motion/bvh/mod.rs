//! BVH read and write: the file form at the edge of the runtime [`Motion`].
//!
//! # Reading
//! One parser reads the numbers: the `bvh_anim` 0.4 crate. That crate calls itself "alpha
//! quality", and it is (see `docs/bvh-reader.md`): it panics on a second `HIERARCHY`, a nameless `ROOT`/`JOINT` or an `End`
//! without `Site`, aborts the whole process when a `Frames:` or `CHANNELS` count makes it reserve
//! too much memory, silently accepts a `CHANNELS` count that disagrees with the names listed, and
//! misreads an `End Site` beside a child joint and a leaf joint without an `End Site`. So every byte
//! it sees has first passed our own validator ([`parse`] does both, see `read.rs`):
//!
//! 1. The validator checks UTF-8, the limits ([`MAX_FILE_BYTES`], [`MAX_DEPTH`], [`MAX_JOINTS`]),
//!    the whole hierarchy (one `HIERARCHY`, one `ROOT`, named joints, `End Site`, balanced braces,
//!    an `OFFSET` of three numerals per block, `CHANNELS` counts that match their names and form a
//!    valid set), the `MOTION` header (a `Frames:` count, a `Frame Time:` from
//!    [`MIN_FRAME_TIME_SECS`] to [`MAX_FRAME_TIME_SECS`]) and the
//!    shape of every row: exactly one numeral per channel. It reads no motion value: a numeral is
//!    only checked to be spelled as one.
//! 2. It hands `bvh_anim` a copy in which the `Frames:` count is the number of complete rows
//!    actually present (so its up-front reservation is bounded by the file's real size) and a
//!    truncated final row is blanked out. An `End Site` beside child joints (Xsens MVN writes one
//!    for a held prop) is blanked out too, and its `OFFSET` read by us as `bvh_anim` would (an
//!    `f32`, widened the same way); so is one under the `ROOT`, which `bvh_anim` would write over
//!    the root's offset. A leaf joint without an `End Site`, and the root of a one-joint
//!    skeleton, get `End Site { OFFSET 0 0 0 }` inserted before their `}`: `bvh_anim` misplaces
//!    the joints after the first and drops the second (whose offset is then read by us). Line
//!    numbers in messages are the file's own (the inserted lines are mapped back).
//! 3. The call runs inside [`std::panic::catch_unwind`] as a last defence.
//! 4. The skeleton is built from our own hierarchy walk (names, parents, channels), with the
//!    offsets and every motion value as `bvh_anim` read them. A cheap structural invariant (the same
//!    joints, parents and channels, the same row and channel counts) makes any disagreement an
//!    error, never a misread; a value that `bvh_anim` read as NaN or infinite (an `f32` overflow) is
//!    an error naming its line.
//!
//! `bvh_anim` stores numbers as `f32`. They are widened to `f64` through their shortest decimal
//! form, which gives back exactly the file's decimal for values with up to seven significant digits
//! (every capture we have), and is never further than half an `f32` step from it otherwise. The
//! frame time is our own reading of the header: `bvh_anim` keeps it as whole nanoseconds.
//! `docs/bvh-reader.md` gives the measured reasons for what stays ours.
//!
//! # Policy: warnings and errors
//! - A `Frames:` count that disagrees with the rows present loads the rows present, with a warning.
//! - An `End Site` beside child joints is an extra leaf offset of its joint: it is kept as the
//!   joint's `end_site` and the children are kept too; the writer writes it back after them. A
//!   leaf joint without an `End Site` loads with a zero tip (`end_site` of zero), which the writer
//!   writes as an `End Site`. An `End Site` under the `ROOT` is the root's tip the same way, and a
//!   skeleton of one joint (a prop, a camera) loads too.
//! - A final row with too few values (a file cut short) is dropped with a warning; a short row
//!   anywhere else is an error.
//! - Non-numeric, NaN or infinite values, rows with too many values, a frame time outside
//!   [`MIN_FRAME_TIME_SECS`]..=[`MAX_FRAME_TIME_SECS`], and every structural problem are errors
//!   naming the line.
//! - A joint name with a control or invisible formatting character (ESC, NUL, U+202E…,
//!   [`crate::files::is_unprintable`]) is an error: names are printed, and such a name could
//!   retitle or clear a terminal. Every token quoted in an error is escaped the same way.
//! - A `Frames: 0` file with no rows (an armature template) is an error saying that the file has a
//!   skeleton but no motion.
//!
//! # Runtime form
//! Joints are stored depth-first, parents first, in file order. A joint's rotation is the product
//! of its rotation channels in listed order ([`rotation::quat_from_channels`](super::rotation::quat_from_channels),
//! radians). Position channels replace the joint's `OFFSET` as its local translation (Bandai files
//! have six channels on every joint); without them the translation is the `OFFSET`.
//!
//! # Writing
//! [`write()`] is our own exporter (`bvh_anim`'s writes two decimals and wrong frame times): the same
//! joint names, offsets, channel order and `End Site`s; the frame time in its shortest exact form;
//! channel values with six decimals, rotations as Euler angles in each joint's own channel order,
//! in degrees. [`save`] writes the bytes through [`crate::files::write_atomic`].

mod error;
mod read;
mod write;

use std::path::Path;

pub use error::BvhError;
pub use read::{load, load_reporting, parse, parse_reporting};
pub use write::{save, write};

use super::Motion;

/// The largest file [`load`] and [`parse`] accept, in bytes (512 MiB).
pub const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;
/// The shortest `Frame Time:` the loader accepts, in seconds: 10 µs, 100,000 frames a second,
/// fifty times the fastest optical capture systems. Anything shorter is a typo or a hostile
/// file, and the writer's shortest decimal of every time in the bounds stays far inside the
/// loader's 64-character limit for a number, so every accepted file can be written back and read.
pub const MIN_FRAME_TIME_SECS: f64 = 1e-5;
/// The longest `Frame Time:` the loader accepts, in seconds: one frame a minute. A pose file
/// with one frame often says 1 s; a capture with frames more than a minute apart is no capture.
pub const MAX_FRAME_TIME_SECS: f64 = 60.0;
/// The most memory the poses of a loaded motion may take, in bytes (4 GiB): a 512 MiB file of
/// short rows of a tiny skeleton would otherwise unpack to many times its size. A real capture of
/// 31 joints takes about 1.8 kB a frame, so this is some 2.3 million frames, over five hours at
/// 120 fps.
pub const MAX_POSE_BYTES: u64 = 4 * 1024 * 1024 * 1024;
/// The deepest nesting of `{` blocks the loader accepts.
pub const MAX_DEPTH: usize = 256;
/// The most joints (`ROOT` and `JOINT`, not `End Site`) the loader accepts.
pub const MAX_JOINTS: usize = 10_000;

/// The largest magnitude of an `OFFSET` or channel value: a thousand kilometres in millimetres,
/// or nearly three million turns in degrees, far past any capture. Within it the squared
/// distances of the analysis cannot overflow, so a wild value is refused on its line rather
/// than turning the search's scores to NaN.
pub const MAX_VALUE: f64 = 1e9;

/// A loaded motion and the problems that were tolerated while loading it.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The motion in runtime form.
    pub motion: Motion,
    /// User-facing sentences naming the file and line of each tolerated problem.
    pub warnings: Vec<String>,
}

/// The name used for `path` in messages: the path as it was given, so that two files of one
/// name in two folders are told apart, with control characters escaped
/// ([`crate::files::printable`]).
fn file_label(path: &Path) -> String {
    crate::files::printable(&path.display().to_string()).into_owned()
}

/// Tokens as `bvh_anim` splits hierarchy and `Frames:` lines: on ASCII whitespace and `:`.
fn bvh_tokens(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c.is_ascii_whitespace() || c == ':')
        .filter(|t| !t.is_empty())
}

/// Fixtures shared by the reader's and the writer's tests.
#[cfg(test)]
mod fixtures {
    use glam::DQuat;

    use super::{BvhError, Loaded, parse};
    use crate::motion::Axis;
    use crate::motion::rotation;

    /// A two-joint file; the reader's tests give the line numbers they assert.
    pub(super) const SMALL: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 10 20 30 40 50 60
4 5 6 0 0 0 0 0 90
";

    /// `SMALL` with its 1-based line `n` replaced.
    pub(super) fn with_line(n: usize, text: &str) -> String {
        let mut lines: Vec<&str> = SMALL.lines().collect();
        lines[n - 1] = text;
        lines.join("\n") + "\n"
    }

    /// Parses `text` as `t.bvh`, failing the test on an error.
    pub(super) fn ok(text: &str) -> Loaded {
        match parse(text.as_bytes(), "t.bvh") {
            Ok(l) => l,
            Err(e) => panic!("{e}"),
        }
    }

    /// Parses `text` as `t.bvh`, failing the test unless it is an error that names the file.
    pub(super) fn err(text: impl AsRef<[u8]>) -> BvhError {
        match parse(text.as_ref(), "t.bvh") {
            Ok(_) => panic!("loaded, expected an error"),
            Err(e) => {
                assert!(e.to_string().starts_with("t.bvh"), "{e}");
                e
            }
        }
    }

    /// The rotation of these channels with these angles in degrees.
    pub(super) fn deg(axes: &[Axis], angles: &[f64]) -> DQuat {
        let rad: Vec<f64> = angles.iter().map(|a| a.to_radians()).collect();
        rotation::quat_from_channels(axes, &rad)
    }

    /// Whether two rotations agree to 1e-9 rad.
    pub(super) fn close(a: DQuat, b: DQuat) -> bool {
        rotation::rotation_angle_between(a, b) < 1e-9
    }
}
