//! [`BvhError`]: why a BVH file could not be read or written, with the file and line.

use std::io;

use thiserror::Error;

use crate::motion::MotionError;

/// Why a BVH file could not be read or written. Every variant names the file; those about a place
/// in the file name its 1-based line.
#[derive(Debug, Error)]
pub enum BvhError {
    /// The file could not be read, written or renamed.
    #[error("{file}: {cause}")]
    Io {
        /// The file name.
        file: String,
        /// The underlying error (in the message, not a `source`: see [`crate::files`]).
        cause: io::Error,
    },
    /// The path is a directory, a device or another file that is not read as a capture.
    #[error("{file}: {what}")]
    NotAFile {
        /// The file name.
        file: String,
        /// What the path is instead, as a sentence fragment ("is a directory, not a file").
        what: &'static str,
    },
    /// The file is larger than [`MAX_FILE_BYTES`](super::MAX_FILE_BYTES).
    #[error("{file}: the file has {bytes} bytes, more than the limit of {limit}")]
    TooLarge {
        /// The file name.
        file: String,
        /// The file's size, or a lower bound on it.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// The poses would take more memory than [`MAX_POSE_BYTES`](super::MAX_POSE_BYTES).
    #[error(
        "{file}: {frames} frames of {joints} joints would take {gib:.1} GiB, more than the \
         loader's limit of {limit_gib} GiB"
    )]
    TooManyFrames {
        /// The file name.
        file: String,
        /// The complete rows.
        frames: usize,
        /// The joints.
        joints: usize,
        /// The memory they would take.
        gib: f64,
        /// The limit.
        limit_gib: u64,
    },
    /// A byte sequence is not valid UTF-8.
    #[error("{file}:{line}: not UTF-8 text (byte 0x{byte:02X} at column {column})")]
    NotUtf8 {
        /// The file name.
        file: String,
        /// The line holding the first bad byte.
        line: usize,
        /// The 1-based byte column of the bad byte.
        column: usize,
        /// The bad byte.
        byte: u8,
    },
    /// The file breaks the BVH grammar.
    #[error("{file}:{line}: {message}")]
    Syntax {
        /// The file name.
        file: String,
        /// The line at fault (the last line when the file ends early).
        line: usize,
        /// What is wrong, as a sentence fragment.
        message: String,
    },
    /// A `CHANNELS` count disagrees with the channel names listed after it.
    #[error("{file}:{line}: CHANNELS says {declared} but lists {listed} names")]
    ChannelCount {
        /// The file name.
        file: String,
        /// The `CHANNELS` line.
        line: usize,
        /// The count the line gives.
        declared: usize,
        /// The number of names it lists.
        listed: usize,
    },
    /// A `CHANNELS` line lists a set the loader cannot interpret.
    #[error("{file}:{line}: unsupported CHANNELS set: {message}")]
    BadChannels {
        /// The file name.
        file: String,
        /// The `CHANNELS` line.
        line: usize,
        /// What is wrong with the set.
        message: String,
    },
    /// The hierarchy nests deeper than [`MAX_DEPTH`](super::MAX_DEPTH).
    #[error("{file}:{line}: the hierarchy nests deeper than {limit} levels")]
    TooDeep {
        /// The file name.
        file: String,
        /// The line of the `{` that went too deep.
        line: usize,
        /// The limit.
        limit: usize,
    },
    /// The hierarchy has more than [`MAX_JOINTS`](super::MAX_JOINTS) joints.
    #[error("{file}:{line}: the hierarchy has more than {limit} joints")]
    TooManyJoints {
        /// The file name.
        file: String,
        /// The line of the joint over the limit.
        line: usize,
        /// The limit.
        limit: usize,
    },
    /// The frame time is not a number of seconds from
    /// [`MIN_FRAME_TIME_SECS`](super::MIN_FRAME_TIME_SECS) to
    /// [`MAX_FRAME_TIME_SECS`](super::MAX_FRAME_TIME_SECS).
    #[error(
        "{file}:{line}: Frame Time {value} is not a number of seconds from {} to {}",
        super::MIN_FRAME_TIME_SECS,
        super::MAX_FRAME_TIME_SECS
    )]
    BadFrameTime {
        /// The file name.
        file: String,
        /// The `Frame Time:` line.
        line: usize,
        /// The value as written.
        value: String,
    },
    /// A motion value is not a finite number within [`super::MAX_VALUE`].
    #[error(
        "{file}:{line}: value {index} `{token}` is not a number from -{max:e} to {max:e}",
        max = super::MAX_VALUE
    )]
    BadValue {
        /// The file name.
        file: String,
        /// The motion line.
        line: usize,
        /// The 1-based position of the value on its line.
        index: usize,
        /// The value as written (cut to 40 characters).
        token: String,
    },
    /// A motion row has the wrong number of values (and is not a truncated final row).
    #[error("{file}:{line}: the row has {got} values, the hierarchy declares {expected} channels")]
    RowLength {
        /// The file name.
        file: String,
        /// The motion line.
        line: usize,
        /// The number of values on the line.
        got: usize,
        /// The hierarchy's channel count.
        expected: usize,
    },
    /// `bvh_anim` refused the validated file.
    #[error("{file}{}: bvh_anim could not read the file: {message}", line_suffix(*.line))]
    Library {
        /// The file name.
        file: String,
        /// The line `bvh_anim` blames, when it names one.
        line: Option<usize>,
        /// `bvh_anim`'s message.
        message: String,
    },
    /// `bvh_anim` panicked (caught); the validator should have prevented it.
    #[error("{file}: bvh_anim panicked while reading the file: {message}")]
    LibraryPanic {
        /// The file name.
        file: String,
        /// The panic message.
        message: String,
    },
    /// `bvh_anim` read a different structure (joints, parents, channels, rows) from our own
    /// hierarchy walk and row count.
    #[error("{file}{}: bvh_anim and the validator disagree: {message}", line_suffix(*.line))]
    Mismatch {
        /// The file name.
        file: String,
        /// The line concerned, when one is.
        line: Option<usize>,
        /// What differs.
        message: String,
    },
    /// The data read does not form a valid runtime motion.
    #[error("{file}: {cause}")]
    Motion {
        /// The file name.
        file: String,
        /// The invariant broken (in the message, not a `source`: see [`crate::files`]).
        cause: MotionError,
    },
}

/// `:N` for a line number, nothing for none.
fn line_suffix(line: Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

impl BvhError {
    /// The file name the error names.
    pub fn file(&self) -> &str {
        match self {
            BvhError::Io { file, .. }
            | BvhError::NotAFile { file, .. }
            | BvhError::TooLarge { file, .. }
            | BvhError::TooManyFrames { file, .. }
            | BvhError::NotUtf8 { file, .. }
            | BvhError::Syntax { file, .. }
            | BvhError::ChannelCount { file, .. }
            | BvhError::BadChannels { file, .. }
            | BvhError::TooDeep { file, .. }
            | BvhError::TooManyJoints { file, .. }
            | BvhError::BadFrameTime { file, .. }
            | BvhError::BadValue { file, .. }
            | BvhError::RowLength { file, .. }
            | BvhError::Library { file, .. }
            | BvhError::LibraryPanic { file, .. }
            | BvhError::Mismatch { file, .. }
            | BvhError::Motion { file, .. } => file,
        }
    }

    /// The 1-based line the error is about, when it is about one.
    pub fn line(&self) -> Option<usize> {
        match self {
            BvhError::NotUtf8 { line, .. }
            | BvhError::Syntax { line, .. }
            | BvhError::ChannelCount { line, .. }
            | BvhError::BadChannels { line, .. }
            | BvhError::TooDeep { line, .. }
            | BvhError::TooManyJoints { line, .. }
            | BvhError::BadFrameTime { line, .. }
            | BvhError::BadValue { line, .. }
            | BvhError::RowLength { line, .. } => Some(*line),
            BvhError::Library { line, .. } | BvhError::Mismatch { line, .. } => *line,
            BvhError::Io { .. }
            | BvhError::NotAFile { .. }
            | BvhError::TooLarge { .. }
            | BvhError::TooManyFrames { .. }
            | BvhError::LibraryPanic { .. }
            | BvhError::Motion { .. } => None,
        }
    }
}
