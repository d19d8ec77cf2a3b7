//! The BVH reader: our validator in front of `bvh_anim`, which reads every number once.
//!
//! The validator walks the hierarchy and the header and checks the shape of each motion row, but
//! it computes no offset or motion value; those come from `bvh_anim` alone. See the parent module
//! for the order of the steps and `docs/bvh-reader.md` for what stays ours and why.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use glam::DVec3;

use super::{
    BvhError, Loaded, MAX_DEPTH, MAX_FILE_BYTES, MAX_FRAME_TIME_SECS, MAX_JOINTS, MAX_POSE_BYTES,
    MIN_FRAME_TIME_SECS, bvh_tokens, file_label,
};
use crate::motion::rotation;
use crate::motion::{Axis, Channel, ChannelKind, Joint, Motion, Pose, Skeleton};

pub fn load(path: &Path) -> Result<Loaded, BvhError> {
    load_reporting(path, &|_| {})
}

/// [`load`], calling `progress` with the fraction done (0 to 1): reading the file is the first
/// 30 %, checking it and parsing the rest, by stage.
pub fn load_reporting(path: &Path, progress: &dyn Fn(f64)) -> Result<Loaded, BvhError> {
    use crate::files::ReadError;
    let file = file_label(path);
    let bytes = crate::files::read_capped(path, MAX_FILE_BYTES, &|f| progress(0.3 * f)).map_err(
        |e| match e {
            ReadError::Directory { .. } => BvhError::NotAFile {
                file: file.clone(),
                what: "is a directory, not a BVH file",
            },
            ReadError::NotAFile { .. } => BvhError::NotAFile {
                file: file.clone(),
                what: "is not a regular file (a device or socket), so it was not read",
            },
            ReadError::TooLarge { bytes, limit, .. } => BvhError::TooLarge {
                file: file.clone(),
                bytes,
                limit,
            },
            ReadError::Io { cause, .. } => BvhError::Io {
                file: file.clone(),
                cause,
            },
        },
    )?;
    parse_reporting(&bytes, &file, &|f| progress(0.3 + 0.7 * f))
}

/// Parses BVH bytes; `source` is the file name used in messages and warnings.
pub fn parse(bytes: &[u8], source: &str) -> Result<Loaded, BvhError> {
    parse_reporting(bytes, source, &|_| {})
}

/// [`parse`], calling `progress` after each stage.
pub fn parse_reporting(
    bytes: &[u8],
    source: &str,
    progress: &dyn Fn(f64),
) -> Result<Loaded, BvhError> {
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(BvhError::TooLarge {
            file: source.to_owned(),
            bytes: bytes.len() as u64,
            limit: MAX_FILE_BYTES,
        });
    }
    let text = check_utf8(bytes, source)?;
    // A byte-order mark would hide the HIERARCHY keyword from bvh_anim; it is not on a line of its
    // own, so removing it keeps line numbers.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let scan = validate(text, source)?;
    if scan.rows == 0 {
        // A capture with no poses has nothing to classify, play or draw.
        return Err(no_motion(
            source,
            scan.frame_time_line + 1,
            scan.joints.len(),
        ));
    }
    check_pose_memory(scan.rows, scan.joints.len(), MAX_POSE_BYTES, source)?;
    progress(0.2);
    let sanitised = sanitise(text, &scan);
    let bvh = run_bvh_anim(&sanitised, &scan, source)?;
    progress(0.8);
    let motion = convert(&bvh, &scan, text, source)?;
    progress(1.0);
    Ok(Loaded {
        motion,
        warnings: scan.warnings,
    })
}

/// Refuses a motion whose `rows` poses of `joints` joints would take more than `limit` bytes.
fn check_pose_memory(rows: usize, joints: usize, limit: u64, file: &str) -> Result<(), BvhError> {
    // A pose is two vectors (48 bytes of headers, 16 of allocator slack) and 56 bytes a joint.
    let pose_bytes = (rows as u64).saturating_mul((joints as u64).saturating_mul(56) + 64);
    if pose_bytes > limit {
        return Err(BvhError::TooManyFrames {
            file: file.to_owned(),
            frames: rows,
            joints,
            gib: pose_bytes as f64 / f64::from(1u32 << 30),
            limit_gib: limit >> 30,
        });
    }
    Ok(())
}

/// The error for a file with a hierarchy of `joints` joints but no frame, at `line`.
fn no_motion(file: &str, line: usize, joints: usize) -> BvhError {
    syntax(
        file,
        line,
        format!(
            "the file has a skeleton ({joints} joints) but no motion: the MOTION section has no \
             complete frame"
        ),
    )
}

/// Checks UTF-8, naming the line and column of the first bad byte.
fn check_utf8<'a>(bytes: &'a [u8], file: &str) -> Result<&'a str, BvhError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let before = &bytes[..at];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |p| p + 1);
        BvhError::NotUtf8 {
            file: file.to_owned(),
            line,
            column: at - line_start + 1,
            byte: bytes.get(at).copied().unwrap_or(0),
        }
    })
}

// ------------------------------------------------------------------------------------------------
// Validator
// ------------------------------------------------------------------------------------------------

/// One joint as the validator walked it. The offsets are only located (by line), never read:
/// their values come from `bvh_anim`.
#[derive(Debug)]
struct ScanJoint {
    name: String,
    parent: Option<usize>,
    line: usize,
    /// The line of the joint's `OFFSET`.
    offset_line: Option<usize>,
    channels: Option<Vec<Channel>>,
    /// The line of the `OFFSET` in the joint's `End Site`, when it has one.
    end_site_line: Option<usize>,
    /// The lines of the `End Site` keyword and of the `}` closing its block.
    end_site_block: Option<(usize, Option<usize>)>,
    /// The line of the `}` closing the joint's block.
    close_line: Option<usize>,
    has_children: bool,
}

/// How a joint's `End Site` reaches the runtime skeleton.
#[derive(Clone, Copy, Debug, PartialEq)]
enum EndSiteForm {
    /// No End Site: the joint has children.
    None,
    /// The joint's only child, as bvh_anim expects it: bvh_anim reads the offset.
    Standard(usize),
    /// Beside child joints (Xsens MVN writes this for a held prop), or under the root: hidden
    /// from bvh_anim, which would misplace the joints after the first or write the second over the
    /// root's offset, and read by us from this `OFFSET` line.
    Hidden(usize),
    /// A leaf joint without one: bvh_anim is handed `End Site { OFFSET 0 0 0 }`, which it needs
    /// to place the joint, and the tip is zero.
    Missing,
}

impl ScanJoint {
    /// How this joint's End Site, if any, is read.
    fn end_site_form(&self) -> EndSiteForm {
        match (self.end_site_line, self.has_children, self.parent) {
            (Some(line), false, Some(_)) => EndSiteForm::Standard(line),
            (Some(line), _, _) => EndSiteForm::Hidden(line),
            (None, true, _) => EndSiteForm::None,
            (None, false, _) => EndSiteForm::Missing,
        }
    }

    /// Whether this is the root of a one-joint skeleton (a prop or a camera). bvh_anim stores a
    /// root only when a JOINT or an End Site follows it, so it is handed a zero End Site, which it
    /// writes over the root's offset: that offset is then ours to read.
    fn is_lone_root(&self) -> bool {
        self.parent.is_none() && !self.has_children
    }
}

/// A replacement for one line of the text handed to `bvh_anim`.
#[derive(Debug)]
struct LineEdit {
    /// 0-based line index.
    index: usize,
    text: String,
}

/// What the validator learnt: the structure, the header, and the number of rows.
#[derive(Debug)]
struct Scan {
    joints: Vec<ScanJoint>,
    channel_count: usize,
    /// Our reading of `Frame Time:` (see the module docs of the parent for why it is ours).
    frame_time_secs: f64,
    /// The `Frame Time:` line, 1-based.
    frame_time_line: usize,
    /// Complete rows, the frames that will load.
    rows: usize,
    edits: Vec<LineEdit>,
    warnings: Vec<String>,
}

/// The lines of `text` with their 1-based numbers, without `\n` or a trailing `\r`.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n').enumerate().map(|(i, l)| {
        let l = l.strip_suffix('\r').unwrap_or(l);
        (i + 1, l)
    })
}

/// Words separated by ASCII whitespace.
fn words(line: &str) -> impl Iterator<Item = &str> {
    line.split_ascii_whitespace()
}

/// Cuts a token for a message (to 40 characters), with its control characters escaped.
fn shorten(token: &str) -> String {
    crate::files::excerpt(token, 40)
}

/// The longest number token the loader accepts. Real files never come close; the cap keeps
/// pathological digit strings away from bvh_anim's unmaintained float parser (lexical-core 0.4).
const MAX_NUMBER_CHARS: usize = 64;

/// Whether `token` is spelled as a finite decimal numeral, at most [`MAX_NUMBER_CHARS`] long:
/// `[+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?`. This is the finite part of Rust's
/// `f64` grammar (it also takes `inf` and `nan`), checked byte by byte without computing the value.
/// Everything else (words, `nan`, `inf`, a `:` that bvh_anim would split an OFFSET on, a
/// non-ASCII space that it would split a row on) is refused here, so bvh_anim is only ever handed
/// rows of numerals whose tokens it splits exactly as we count them.
fn is_numeral(token: &str) -> bool {
    let b = token.as_bytes();
    if b.len() > MAX_NUMBER_CHARS {
        return false;
    }
    let digits = |i: &mut usize| {
        let start = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - start
    };
    let mut i = 0;
    if matches!(b.first(), Some(b'+' | b'-')) {
        i += 1;
    }
    let mut mantissa = digits(&mut i);
    if b.get(i) == Some(&b'.') {
        i += 1;
        mantissa += digits(&mut i);
    }
    if mantissa == 0 {
        return false;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return false;
        }
    }
    i == b.len()
}

/// Parses a number as the loader accepts it: a numeral ([`is_numeral`]), finite and within `f32`
/// range (bvh_anim stores `f32`). Only for the values bvh_anim never sees: the `Frame Time:` (it
/// keeps whole nanoseconds) and a truncated final row, which is dropped but must still be numbers.
fn finite_number(token: &str) -> Option<f64> {
    if !is_numeral(token) {
        return None;
    }
    let v: f64 = token.parse().ok()?;
    (v.is_finite() && v.abs() <= f64::from(f32::MAX)).then_some(v)
}

/// An open `{` block in the hierarchy.
#[derive(Clone, Copy, Debug)]
enum Block {
    /// A ROOT or JOINT block, by joint index.
    Joint(usize),
    /// An End Site block of this joint.
    EndSite(usize),
}

/// A keyword waiting for its `{`.
#[derive(Clone, Copy, Debug)]
struct Pending {
    block: Block,
    line: usize,
}

/// Parses a channel name as bvh_anim does (case-sensitive).
fn channel_from_name(name: &str) -> Option<Channel> {
    let (kind, axis) = match name {
        "Xposition" => (ChannelKind::Position, Axis::X),
        "Yposition" => (ChannelKind::Position, Axis::Y),
        "Zposition" => (ChannelKind::Position, Axis::Z),
        "Xrotation" => (ChannelKind::Rotation, Axis::X),
        "Yrotation" => (ChannelKind::Rotation, Axis::Y),
        "Zrotation" => (ChannelKind::Rotation, Axis::Z),
        _ => return None,
    };
    Some(Channel { kind, axis })
}

/// The validator's walk of the whole text. See the parent module's docs for what it checks.
fn validate(text: &str, file: &str) -> Result<Scan, BvhError> {
    let mut lines = numbered_lines(text).filter(|(_, l)| !l.trim_ascii().is_empty());
    let mut last_line = text.split('\n').count();
    if text.ends_with('\n') {
        // The empty piece after a final newline is not a line.
        last_line = last_line.saturating_sub(1).max(1);
    }
    let hierarchy_line = hierarchy_keyword(lines.next(), file)?;
    let mut walker = Walker {
        file,
        hierarchy_line,
        joints: Vec::new(),
        stack: Vec::new(),
        pending: None,
    };
    let mut closed = false;
    for (n, line) in lines.by_ref() {
        if walker.line(n, line)? {
            closed = true;
            break;
        }
    }
    if !closed {
        return Err(walker.unclosed(last_line));
    }
    let joints = walker.joints;
    let channel_count: usize = joints
        .iter()
        .map(|j| j.channels.as_ref().map_or(0, Vec::len))
        .sum();
    let header = motion_header(
        &mut lines,
        last_line,
        hierarchy_line,
        &joints,
        channel_count,
        file,
    )?;
    let (rows, short_row) = count_rows(lines, channel_count, file)?;
    Ok(finish_scan(
        joints,
        channel_count,
        &header,
        rows,
        short_row,
        file,
    ))
}

/// A `Syntax` error of `file` at `line`.
fn syntax(file: &str, line: usize, message: String) -> BvhError {
    BvhError::Syntax {
        file: file.to_owned(),
        line,
        message,
    }
}

/// Checks the first non-blank line, which must be `HIERARCHY`, and returns its number.
fn hierarchy_keyword(first: Option<(usize, &str)>, file: &str) -> Result<usize, BvhError> {
    match first {
        None => Err(syntax(
            file,
            1,
            "the file is empty; expected HIERARCHY".into(),
        )),
        Some((n, l)) => {
            if words(l).ne(["HIERARCHY"]) {
                return Err(syntax(
                    file,
                    n,
                    format!("expected HIERARCHY, found `{}`", shorten(l.trim_ascii())),
                ));
            }
            Ok(n)
        }
    }
}

/// The hierarchy walk between `HIERARCHY` and the `}` that closes the `ROOT` block: one method
/// per keyword, each checking its line against the joints and blocks seen so far.
struct Walker<'f> {
    file: &'f str,
    /// The `HIERARCHY` line, 1-based (named when a second one turns up).
    hierarchy_line: usize,
    joints: Vec<ScanJoint>,
    /// The open `{` blocks, innermost last.
    stack: Vec<Block>,
    /// A `ROOT`, `JOINT` or `End Site` still waiting for its `{`.
    pending: Option<Pending>,
}

impl Walker<'_> {
    /// A `Syntax` error at `line`.
    fn syntax(&self, line: usize, message: String) -> BvhError {
        syntax(self.file, line, message)
    }

    /// Checks hierarchy line `n`; true once the `ROOT` block is closed.
    fn line(&mut self, n: usize, line: &str) -> Result<bool, BvhError> {
        let first = bvh_tokens(line).next().unwrap_or("");
        let ws: Vec<&str> = words(line).take(64).collect();
        if let Some(p) = self.pending
            && first != "{"
        {
            return Err(self.syntax(
                n,
                format!(
                    "expected `{{` after line {}, found `{}`",
                    p.line,
                    shorten(first)
                ),
            ));
        }
        match first {
            "HIERARCHY" => Err(self.syntax(
                n,
                format!(
                    "a second HIERARCHY (the first is on line {})",
                    self.hierarchy_line
                ),
            )),
            "ROOT" | "JOINT" => self.joint(n, line, first, &ws).map(|()| false),
            "End" => self.end_site(n, line, &ws).map(|()| false),
            "{" => self.open(n, line, &ws).map(|()| false),
            "}" => self.close(n, line, &ws),
            "OFFSET" => self.offset(n, line, &ws).map(|()| false),
            "CHANNELS" => self.channels(n, line, &ws).map(|()| false),
            "MOTION" if self.joints.is_empty() => Err(self.syntax(
                n,
                "MOTION before any ROOT: the hierarchy has no joints".into(),
            )),
            "MOTION" => Err(self.syntax(
                n,
                format!(
                    "MOTION before the hierarchy is closed ({} `{{` still open)",
                    self.stack.len()
                ),
            )),
            other => Err(self.syntax(
                n,
                format!("unexpected `{}` in the hierarchy", shorten(other)),
            )),
        }
    }

    /// The error for a file that ends before the `ROOT` block is closed.
    fn unclosed(&self, last_line: usize) -> BvhError {
        self.syntax(
            last_line,
            if self.joints.is_empty() {
                "the file ends before a ROOT".into()
            } else {
                format!(
                    "the file ends inside the hierarchy ({} `{{` still open)",
                    self.stack.len()
                )
            },
        )
    }

    /// `ROOT name` or `JOINT name` (`keyword`): a new joint, waiting for its `{`.
    fn joint(&mut self, n: usize, line: &str, keyword: &str, ws: &[&str]) -> Result<(), BvhError> {
        if ws.first() != Some(&keyword) {
            return Err(self.syntax(
                n,
                format!(
                    "expected `{keyword} <name>`, found `{}`",
                    shorten(line.trim())
                ),
            ));
        }
        let parent = self.parent_of(n, keyword == "ROOT")?;
        let name = match ws.get(1) {
            Some(name) if bvh_tokens(name).next().is_some() => (*name).to_owned(),
            _ => return Err(self.syntax(n, format!("{keyword} has no name"))),
        };
        if name.chars().any(crate::files::is_unprintable) {
            // A name is printed in messages, lists and files: one that could retitle or clear a
            // terminal, or reorder the text around it, is refused rather than carried along.
            return Err(self.syntax(
                n,
                format!(
                    "the name of {keyword} `{}` has a control or invisible formatting character",
                    shorten(&name)
                ),
            ));
        }
        if ws.len() > 2 {
            return Err(self.syntax(
                n,
                format!(
                    "unexpected `{}` after the name of {keyword} {name}",
                    shorten(ws[2])
                ),
            ));
        }
        if self.joints.len() >= MAX_JOINTS {
            return Err(BvhError::TooManyJoints {
                file: self.file.to_owned(),
                line: n,
                limit: MAX_JOINTS,
            });
        }
        if let Some(p) = parent {
            self.joints[p].has_children = true;
        }
        self.joints.push(ScanJoint {
            name,
            parent,
            line: n,
            offset_line: None,
            channels: None,
            end_site_line: None,
            end_site_block: None,
            close_line: None,
            has_children: false,
        });
        self.pending = Some(Pending {
            block: Block::Joint(self.joints.len() - 1),
            line: n,
        });
        Ok(())
    }

    /// The parent of a `ROOT` (`is_root`) or `JOINT` on line `n`: the innermost open joint block.
    fn parent_of(&self, n: usize, is_root: bool) -> Result<Option<usize>, BvhError> {
        match (is_root, self.stack.last()) {
            (true, None) if self.joints.is_empty() => Ok(None),
            (true, _) => {
                Err(self.syntax(n, "a second ROOT: only one skeleton is supported".into()))
            }
            (false, Some(Block::Joint(p))) => Ok(Some(*p)),
            (false, Some(Block::EndSite(_))) => {
                Err(self.syntax(n, "JOINT inside an End Site".into()))
            }
            (false, None) => Err(self.syntax(n, "JOINT outside the ROOT block".into())),
        }
    }

    /// `End Site`: the only child of the innermost joint (not the root), waiting for its `{`.
    fn end_site(&mut self, n: usize, line: &str, ws: &[&str]) -> Result<(), BvhError> {
        if ws != ["End", "Site"] {
            return Err(self.syntax(
                n,
                format!("expected `End Site`, found `{}`", shorten(line.trim())),
            ));
        }
        let owner = match self.stack.last() {
            Some(Block::Joint(j)) => *j,
            _ => return Err(self.syntax(n, "End Site outside a JOINT block".into())),
        };
        let joint = &self.joints[owner];
        if let Some((first, _)) = joint.end_site_block {
            return Err(self.syntax(
                n,
                format!(
                    "a second End Site for {} (the first is on line {first})",
                    joint.name
                ),
            ));
        }
        self.joints[owner].end_site_block = Some((n, None));
        self.pending = Some(Pending {
            block: Block::EndSite(owner),
            line: n,
        });
        Ok(())
    }

    /// `{`: opens the block of the pending keyword.
    fn open(&mut self, n: usize, line: &str, ws: &[&str]) -> Result<(), BvhError> {
        if ws != ["{"] {
            return Err(self.syntax(n, format!("unexpected `{}`", shorten(line.trim()))));
        }
        let Some(p) = self.pending.take() else {
            return Err(self.syntax(n, "`{` without a ROOT, JOINT or End Site before it".into()));
        };
        if self.stack.len() >= MAX_DEPTH {
            return Err(BvhError::TooDeep {
                file: self.file.to_owned(),
                line: n,
                limit: MAX_DEPTH,
            });
        }
        self.stack.push(p.block);
        Ok(())
    }

    /// `}`: closes the innermost block, which must be complete; true when it was the `ROOT`'s.
    fn close(&mut self, n: usize, line: &str, ws: &[&str]) -> Result<bool, BvhError> {
        if ws != ["}"] {
            return Err(self.syntax(n, format!("unexpected `{}`", shorten(line.trim()))));
        }
        match self.stack.pop() {
            None => return Err(self.syntax(n, "`}` without a matching `{`".into())),
            Some(Block::Joint(j)) => {
                self.joints[j].close_line = Some(n);
                let joint = &self.joints[j];
                if joint.offset_line.is_none() {
                    return Err(self.syntax(
                        n,
                        format!("{} (line {}) has no OFFSET", joint.name, joint.line),
                    ));
                }
            }
            Some(Block::EndSite(j)) => {
                if let Some((_, close)) = self.joints[j].end_site_block.as_mut() {
                    *close = Some(n);
                }
                if self.joints[j].end_site_line.is_none() {
                    return Err(self.syntax(
                        n,
                        format!("the End Site of {} has no OFFSET", self.joints[j].name),
                    ));
                }
            }
        }
        Ok(self.stack.is_empty())
    }

    /// `OFFSET x y z`: three numerals, once per joint or End Site block.
    fn offset(&mut self, n: usize, line: &str, ws: &[&str]) -> Result<(), BvhError> {
        if ws.first() != Some(&"OFFSET") || ws.len() != 4 {
            return Err(self.syntax(
                n,
                format!("expected `OFFSET x y z`, found `{}`", shorten(line.trim())),
            ));
        }
        // Only the spelling is checked: bvh_anim reads the values.
        if let Some(tok) = ws[1..].iter().find(|t| !is_numeral(t)) {
            return Err(bad_offset(self.file, n, tok));
        }
        match self.stack.last() {
            Some(Block::Joint(j)) => {
                if self.joints[*j].offset_line.replace(n).is_some() {
                    return Err(
                        self.syntax(n, format!("a second OFFSET for {}", self.joints[*j].name))
                    );
                }
            }
            Some(Block::EndSite(j)) => {
                if self.joints[*j].end_site_line.replace(n).is_some() {
                    return Err(self.syntax(n, "a second OFFSET in an End Site".into()));
                }
            }
            None => return Err(self.syntax(n, "OFFSET outside a joint".into())),
        }
        Ok(())
    }

    /// `CHANNELS n names...`: once per joint block (see [`scan_channels`]).
    fn channels(&mut self, n: usize, line: &str, ws: &[&str]) -> Result<(), BvhError> {
        let Some(Block::Joint(j)) = self.stack.last().copied() else {
            return Err(self.syntax(n, "CHANNELS outside a ROOT or JOINT block".into()));
        };
        if ws.first() != Some(&"CHANNELS") {
            return Err(self.syntax(
                n,
                format!(
                    "expected `CHANNELS n names...`, found `{}`",
                    shorten(line.trim())
                ),
            ));
        }
        let channels = scan_channels(&ws[1..], n, self.file, line)?;
        if self.joints[j].channels.replace(channels).is_some() {
            return Err(self.syntax(n, format!("a second CHANNELS for {}", self.joints[j].name)));
        }
        Ok(())
    }
}

/// The scan from the walk's results: the warnings (repeated joint names, a dropped final row, a
/// `Frames:` count that disagrees with the rows) and the line edits for bvh_anim.
fn finish_scan(
    joints: Vec<ScanJoint>,
    channel_count: usize,
    header: &Header,
    rows: usize,
    short_row: Option<(usize, usize)>,
    file: &str,
) -> Scan {
    let &Header {
        frames_line,
        declared_frames,
        frame_time_line,
        frame_time_secs,
    } = header;
    let mut edits = Vec::new();
    let mut warnings = Vec::new();
    let mut seen = std::collections::HashMap::with_capacity(joints.len());
    for joint in &joints {
        if let Some(first) = seen.insert(joint.name.as_str(), joint.line) {
            warnings.push(format!(
                "{file}:{}: the joint name {} is also used on line {first}; lookups by name find \
                 the first",
                joint.line, joint.name
            ));
            seen.insert(joint.name.as_str(), first);
        }
    }
    end_site_edits(&joints, &mut edits);
    if let Some((line, got)) = short_row {
        warnings.push(format!(
            "{file}:{line}: the last row has only {got} of {channel_count} values (the file was \
             probably cut short); it was dropped"
        ));
        edits.push(LineEdit {
            index: line - 1,
            text: String::new(),
        });
    }
    if declared_frames != rows as u64 {
        warnings.push(format!(
            "{file}:{frames_line}: Frames says {declared_frames} but {rows} complete rows follow; \
             the {rows} rows were loaded"
        ));
    }
    // Always hand bvh_anim canonical header lines: it reserves memory from the frame count, and it
    // reads `Frame Time:` with a stricter tokenizer than ours.
    edits.push(LineEdit {
        index: frames_line - 1,
        text: format!("Frames: {rows}"),
    });
    edits.push(LineEdit {
        index: frame_time_line - 1,
        // Exponent form keeps the line short whatever the magnitude.
        text: format!("Frame Time: {frame_time_secs:e}"),
    });
    edits.sort_by_key(|e| e.index);
    Scan {
        joints,
        channel_count,
        frame_time_secs,
        frame_time_line,
        rows,
        edits,
        warnings,
    }
}

/// The edits that give bvh_anim the End Sites it reads correctly: one beside child joints is
/// blanked out (its offset is ours to read), and a leaf joint without one gets a zero one inserted
/// before its `}` (the only edit that adds lines: see [`Scan::original_line`]).
fn end_site_edits(joints: &[ScanJoint], edits: &mut Vec<LineEdit>) {
    for joint in joints {
        if let (EndSiteForm::Hidden(_), Some((first, Some(last)))) =
            (joint.end_site_form(), joint.end_site_block)
        {
            edits.extend((first..=last).map(|line| LineEdit {
                index: line - 1,
                text: String::new(),
            }));
        }
        let insert = joint.end_site_form() == EndSiteForm::Missing || joint.is_lone_root();
        if let (true, Some(close)) = (insert, joint.close_line) {
            edits.push(LineEdit {
                index: close - 1,
                text: format!("{INSERTED_END_SITE}}}"),
            });
        }
    }
}

/// The End Site handed to bvh_anim for a leaf joint without one, before the joint's `}`.
const INSERTED_END_SITE: &str = "End Site\n{\nOFFSET 0 0 0\n}\n";

impl Scan {
    /// The line of the original text that line `line` (1-based) of the text handed to bvh_anim
    /// comes from: only inserted End Sites add lines, and the lines of one count as the `}` they
    /// were put before.
    fn original_line(&self, line: usize) -> usize {
        let mut added = 0;
        for e in &self.edits {
            let extra = e.text.matches('\n').count();
            if extra == 0 {
                continue;
            }
            let start = e.index + 1 + added;
            if line < start {
                break;
            }
            if line <= start + extra {
                return e.index + 1;
            }
            added += extra;
        }
        line - added
    }
}

/// The `MOTION` header as the validator read it.
struct Header {
    /// The `Frames:` line, 1-based.
    frames_line: usize,
    /// The count it gives, which the rows present may contradict.
    declared_frames: u64,
    /// The `Frame Time:` line, 1-based.
    frame_time_line: usize,
    /// Our reading of the frame time.
    frame_time_secs: f64,
}

/// Checks the `MOTION`, `Frames:` and `Frame Time:` lines that follow the hierarchy.
fn motion_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    last_line: usize,
    hierarchy_line: usize,
    joints: &[ScanJoint],
    channel_count: usize,
    file: &str,
) -> Result<Header, BvhError> {
    let mut header = |what: &str| {
        lines
            .next()
            .ok_or_else(|| syntax(file, last_line, format!("the file ends before {what}")))
    };
    let (n, l) = header("MOTION")?;
    motion_keyword(n, l, hierarchy_line, file)?;
    if channel_count == 0 {
        return Err(syntax(
            file,
            joints.first().map_or(n, |j| j.line),
            "the hierarchy declares no channels, so there is no motion to read".into(),
        ));
    }
    let (frames_line, l) = header("the Frames: line")?;
    let declared_frames = frames_count(frames_line, l, file)?;
    // An armature template says `Frames: 0` and may stop there or give no usable frame time:
    // that is a skeleton without motion, whatever follows.
    let template = |e: BvhError| {
        if declared_frames == 0 {
            no_motion(file, frames_line, joints.len())
        } else {
            e
        }
    };
    let (frame_time_line, l) = header("the Frame Time: line").map_err(template)?;
    let frame_time_secs = frame_time(frame_time_line, l, file).map_err(template)?;
    Ok(Header {
        frames_line,
        declared_frames,
        frame_time_line,
        frame_time_secs,
    })
}

/// Checks that line `n` is `MOTION`, naming a second `HIERARCHY` or `ROOT` found instead.
fn motion_keyword(n: usize, l: &str, hierarchy_line: usize, file: &str) -> Result<(), BvhError> {
    if words(l).eq(["MOTION"]) {
        return Ok(());
    }
    let message = match bvh_tokens(l).next() {
        Some("HIERARCHY") => {
            format!("a second HIERARCHY (the first is on line {hierarchy_line})")
        }
        Some("ROOT") => "a second ROOT: only one skeleton is supported".to_owned(),
        _ => format!(
            "expected MOTION after the hierarchy, found `{}`",
            shorten(l.trim())
        ),
    };
    Err(syntax(file, n, message))
}

/// Reads the count of the `Frames:` line `n`.
fn frames_count(n: usize, l: &str, file: &str) -> Result<u64, BvhError> {
    let toks: Vec<&str> = bvh_tokens(l).take(3).collect();
    match toks.as_slice() {
        ["Frames", count] => count.parse().map_err(|_| {
            syntax(
                file,
                n,
                format!(
                    "Frames: `{}` is not a whole number of frames",
                    shorten(count)
                ),
            )
        }),
        _ => Err(syntax(
            file,
            n,
            format!("expected `Frames: n`, found `{}`", shorten(l.trim())),
        )),
    }
}

/// Reads the `Frame Time:` line `n`: a number of seconds within the loader's bounds.
fn frame_time(n: usize, l: &str, file: &str) -> Result<f64, BvhError> {
    let toks: Vec<&str> = bvh_tokens(l).take(4).collect();
    match toks.as_slice() {
        ["Frame", "Time", value] => match value.parse::<f64>() {
            Ok(t)
                if (MIN_FRAME_TIME_SECS..=MAX_FRAME_TIME_SECS).contains(&t)
                    && is_numeral(value) =>
            {
                Ok(t)
            }
            _ => Err(BvhError::BadFrameTime {
                file: file.to_owned(),
                line: n,
                value: shorten(value),
            }),
        },
        _ => Err(syntax(
            file,
            n,
            format!(
                "expected `Frame Time: seconds`, found `{}`",
                shorten(l.trim())
            ),
        )),
    }
}

/// Checks the shape of the rows, one numeral per channel, without reading their values (they
/// are bvh_anim's to read). Returns the number of complete rows and, for a final row cut short,
/// its line and number of values.
fn count_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    channel_count: usize,
    file: &str,
) -> Result<(usize, Option<(usize, usize)>), BvhError> {
    let mut rows = 0usize;
    let mut short_row: Option<(usize, usize)> = None;
    for (n, l) in lines {
        if let Some((line, got)) = short_row {
            return Err(BvhError::RowLength {
                file: file.to_owned(),
                line,
                got,
                expected: channel_count,
            });
        }
        let mut got = 0;
        for (i, tok) in words(l).enumerate() {
            if i >= channel_count {
                return Err(BvhError::RowLength {
                    file: file.to_owned(),
                    line: n,
                    got: words(l).count(),
                    expected: channel_count,
                });
            }
            if !is_numeral(tok) {
                return Err(bad_value(file, n, i, tok));
            }
            got += 1;
        }
        if got < channel_count {
            // A final row cut short never reaches bvh_anim (it is blanked out), so its values
            // are read here, once, to refuse the same non-numbers as in any other row.
            if let Some((i, tok)) = words(l)
                .enumerate()
                .find(|(_, t)| finite_number(t).is_none())
            {
                return Err(bad_value(file, n, i, tok));
            }
            short_row = Some((n, got));
            continue;
        }
        rows += 1;
    }
    Ok((rows, short_row))
}

/// Checks the words after `CHANNELS`: the count, the names and the set they form.
fn scan_channels(
    ws: &[&str],
    line: usize,
    file: &str,
    text: &str,
) -> Result<Vec<Channel>, BvhError> {
    let bad = |message: String| BvhError::BadChannels {
        file: file.to_owned(),
        line,
        message,
    };
    let Some(count) = ws.first() else {
        return Err(bad("no channel count".into()));
    };
    if count.is_empty() || !count.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad(format!(
            "the count `{}` is not a whole number",
            shorten(count)
        )));
    }
    let listed = words(text).count().saturating_sub(2);
    let declared = count.parse::<usize>().unwrap_or(usize::MAX);
    if declared != listed {
        return Err(BvhError::ChannelCount {
            file: file.to_owned(),
            line,
            declared,
            listed,
        });
    }
    if ![0, 3, 6].contains(&declared) {
        return Err(bad(format!("{declared} channels (expected 0, 3 or 6)")));
    }
    let mut channels = Vec::with_capacity(declared);
    for name in &ws[1..] {
        let channel = channel_from_name(name)
            .ok_or_else(|| bad(format!("unknown channel `{}`", shorten(name))))?;
        channels.push(channel);
    }
    for kind in [ChannelKind::Rotation, ChannelKind::Position] {
        let axes: Vec<Axis> = channels
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| c.axis)
            .collect();
        let distinct = axes.len() != 3 || rotation::is_tait_bryan([axes[0], axes[1], axes[2]]);
        if !(axes.is_empty() || axes.len() == 3 && distinct) {
            let what = match kind {
                ChannelKind::Rotation => "rotation",
                ChannelKind::Position => "position",
            };
            return Err(bad(format!(
                "{} {what} channels {:?} (expected none or three different axes)",
                axes.len(),
                axes
            )));
        }
    }
    Ok(channels)
}

/// The text handed to bvh_anim: the original with the validator's line edits applied.
fn sanitise<'a>(text: &'a str, scan: &Scan) -> Cow<'a, str> {
    if scan.edits.is_empty() {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 32);
    let mut edits = scan.edits.iter().peekable();
    for (i, piece) in text.split('\n').enumerate() {
        if i > 0 {
            out.push('\n');
        }
        match edits.peek() {
            Some(e) if e.index == i => {
                out.push_str(&e.text);
                edits.next();
            }
            _ => out.push_str(piece),
        }
    }
    Cow::Owned(out)
}

/// Whether a value read from the file is one the loader keeps: finite and within
/// [`MAX_VALUE`](super::MAX_VALUE).
fn in_bounds(v: f64) -> bool {
    v.is_finite() && v.abs() <= super::MAX_VALUE
}

/// The error for an `OFFSET` value that is not a number within bounds.
fn bad_offset(file: &str, line: usize, token: &str) -> BvhError {
    BvhError::Syntax {
        file: file.to_owned(),
        line,
        message: format!(
            "OFFSET value `{}` is not a number from -{max:e} to {max:e}",
            shorten(token),
            max = super::MAX_VALUE
        ),
    }
}

/// The error for the motion value at 0-based position `index` of `line`.
fn bad_value(file: &str, line: usize, index: usize, token: &str) -> BvhError {
    BvhError::BadValue {
        file: file.to_owned(),
        line,
        index: index + 1,
        token: shorten(token),
    }
}

/// The text of the 1-based line `n` (for messages about a value bvh_anim read).
fn line_text(text: &str, n: usize) -> &str {
    numbered_lines(text)
        .nth(n.saturating_sub(1))
        .map_or("", |(_, l)| l)
}

/// The 1-based line of frame `frame` (0-based): the rows are the non-blank lines after
/// `Frame Time:`. Only called on the way to an error, so the walk costs nothing on good files.
fn row_line(text: &str, scan: &Scan, frame: usize) -> usize {
    numbered_lines(text)
        .skip(scan.frame_time_line)
        .filter(|(_, l)| !l.trim_ascii().is_empty())
        .nth(frame)
        .map_or(scan.frame_time_line + 1, |(n, _)| n)
}

// ------------------------------------------------------------------------------------------------
// bvh_anim, and the motion built from its numbers and our hierarchy
// ------------------------------------------------------------------------------------------------

/// Runs bvh_anim on the validated text (original line numbers), turning its errors and panics into
/// [`BvhError`]s.
fn run_bvh_anim(text: &str, scan: &Scan, file: &str) -> Result<bvh_anim::Bvh, BvhError> {
    use bvh_anim::errors::{LoadErrorKind, LoadJointsError, LoadMotionError};
    /// A bvh_anim error in our terms: a number it could not read, or its own message.
    enum Refusal {
        Offset {
            line: usize,
            axis: usize,
        },
        Value {
            line: usize,
            index: usize,
        },
        Other {
            line: Option<usize>,
            message: String,
        },
    }
    // Formatting bvh_anim's error is inside the guard too: its `Display` unwraps.
    let outcome = std::panic::catch_unwind(|| {
        bvh_anim::from_bytes(text.as_bytes()).map_err(|e| match e.kind() {
            // bvh_anim numbers lines from 0.
            LoadErrorKind::Joints(LoadJointsError::ParseOffsetError { line, axis, .. }) => {
                Refusal::Offset {
                    line: line + 1,
                    axis: to_axis(*axis).index(),
                }
            }
            LoadErrorKind::Motion(LoadMotionError::ParseMotionSection {
                line,
                channel_index,
                ..
            }) => Refusal::Value {
                line: line + 1,
                index: *channel_index,
            },
            _ => Refusal::Other {
                line: e.line().map(|l| l + 1),
                message: e.to_string(),
            },
        })
    });
    match outcome {
        Ok(Ok(bvh)) => Ok(bvh),
        // Numerals are all it is given, so these two mean lexical-core refused one that Rust's
        // grammar accepts; the message is the same as for any other bad number.
        Ok(Err(Refusal::Offset { line, axis })) => {
            let token = words(line_text(text, line)).nth(axis + 1).unwrap_or("");
            Err(bad_offset(file, scan.original_line(line), token))
        }
        Ok(Err(Refusal::Value { line, index })) => {
            let token = words(line_text(text, line)).nth(index).unwrap_or("");
            Err(bad_value(file, scan.original_line(line), index, token))
        }
        Ok(Err(Refusal::Other { line, message })) => Err(BvhError::Library {
            file: file.to_owned(),
            line: line.map(|l| scan.original_line(l)),
            message: shorten_message(&message),
        }),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".to_owned());
            Err(BvhError::LibraryPanic {
                file: file.to_owned(),
                message,
            })
        }
    }
}

/// bvh_anim's message for ours: cut, with its control characters escaped (it may quote the file).
fn shorten_message(message: &str) -> String {
    crate::files::excerpt(message, 200)
}

/// Widens an `f32` through its shortest decimal form, recovering the file's decimal whenever it
/// had at most seven significant digits (`f64::from` would turn `0.1` into `0.10000000149…`).
/// `docs/bvh-reader.md` measures the difference.
fn widen(x: f32, buf: &mut String) -> f64 {
    buf.clear();
    // Writing to a String cannot fail.
    let _ = write!(buf, "{x}");
    buf.parse().unwrap_or(f64::from(x))
}

/// Our axis for bvh_anim's.
fn to_axis(axis: bvh_anim::Axis) -> Axis {
    match axis {
        bvh_anim::Axis::X => Axis::X,
        bvh_anim::Axis::Y => Axis::Y,
        bvh_anim::Axis::Z => Axis::Z,
    }
}

/// Our channel for bvh_anim's channel type.
fn to_channel(ty: bvh_anim::ChannelType) -> Channel {
    Channel {
        kind: if ty.is_rotation() {
            ChannelKind::Rotation
        } else {
            ChannelKind::Position
        },
        axis: to_axis(ty.axis()),
    }
}

/// Widens a bvh_anim `OFFSET`, refusing NaN and infinity (an `f32` overflow) on its line.
fn offset(
    v: [f32; 3],
    line: Option<usize>,
    text: &str,
    file: &str,
    buf: &mut String,
) -> Result<DVec3, BvhError> {
    let widened = v.map(|x| widen(x, buf));
    match (widened.iter().position(|x| !in_bounds(*x)), line) {
        (None, _) => Ok(DVec3::from_array(widened)),
        (Some(axis), Some(line)) => {
            let token = words(line_text(text, line)).nth(axis + 1).unwrap_or("");
            Err(bad_offset(file, line, token))
        }
        // Every OFFSET the validator let through has a line; this is only for completeness.
        (Some(_), None) => Err(BvhError::Mismatch {
            file: file.to_owned(),
            line: None,
            message: "bvh_anim read an OFFSET the hierarchy walk did not see".into(),
        }),
    }
}

/// Reads the `OFFSET` on line `line` ourselves, for an End Site bvh_anim is not shown: each value
/// as an `f32`, as bvh_anim would store it, then widened the same way ([`widen`]).
fn own_offset(line: usize, text: &str, file: &str) -> Result<DVec3, BvhError> {
    let mut buf = String::new();
    let mut v = [0f64; 3];
    for (slot, tok) in v.iter_mut().zip(words(line_text(text, line)).skip(1)) {
        match tok.parse::<f32>() {
            Ok(x) if in_bounds(f64::from(x)) => *slot = widen(x, &mut buf),
            _ => return Err(bad_offset(file, line, tok)),
        }
    }
    Ok(DVec3::from_array(v))
}

/// A `Mismatch` error: bvh_anim and the validator disagree on the structure.
fn mismatch(file: &str, line: Option<usize>, message: String) -> BvhError {
    BvhError::Mismatch {
        file: file.to_owned(),
        line,
        message,
    }
}

/// Builds the runtime motion from our hierarchy walk and bvh_anim's numbers, after checking the
/// structural invariant: the same joints with the same parents and channels, numbered in file
/// order, and one row of `channel_count` values per complete row the validator counted.
fn convert(bvh: &bvh_anim::Bvh, scan: &Scan, text: &str, file: &str) -> Result<Motion, BvhError> {
    // `Joint::data` borrows from the short-lived view `joints()` yields, so the data is cloned.
    let theirs: Vec<bvh_anim::JointData> = bvh.joints().map(|j| j.data().clone()).collect();
    if theirs.len() != scan.joints.len() {
        return Err(mismatch(
            file,
            None,
            format!(
                "bvh_anim read {} joints, the validator {}",
                theirs.len(),
                scan.joints.len()
            ),
        ));
    }
    let (joints, indices) = convert_joints(&theirs, scan, text, file)?;
    let frames = bvh.frames();
    if frames.len() != scan.rows {
        return Err(mismatch(
            file,
            None,
            format!(
                "bvh_anim read {} frames, the validator {}",
                frames.len(),
                scan.rows
            ),
        ));
    }
    let skeleton = Skeleton::new(joints).map_err(|cause| BvhError::Motion {
        file: file.to_owned(),
        cause,
    })?;
    let poses = convert_poses(bvh, &skeleton, &indices, scan, text, file)?;
    Motion::new(Arc::new(skeleton), scan.frame_time_secs, poses).map_err(|cause| BvhError::Motion {
        file: file.to_owned(),
        cause,
    })
}

/// Our joints with bvh_anim's offsets, and the motion-row index of each joint's channels, after
/// checking each joint against ours ([`check_joint`]) and the total channel count.
fn convert_joints(
    theirs: &[bvh_anim::JointData],
    scan: &Scan,
    text: &str,
    file: &str,
) -> Result<(Vec<Joint>, Vec<Vec<usize>>), BvhError> {
    let mut buf = String::new();
    let mut joints = Vec::with_capacity(theirs.len());
    let mut indices: Vec<Vec<usize>> = Vec::with_capacity(theirs.len());
    let mut next_index = 0usize;
    for (i, (ours, data)) in scan.joints.iter().zip(theirs).enumerate() {
        indices.push(check_joint(i, ours, data, &mut next_index, file)?);
        let end_site = match (data.end_site(), ours.end_site_form()) {
            (None, EndSiteForm::None) => None,
            (Some(e), EndSiteForm::Standard(line)) => {
                Some(offset([e.x, e.y, e.z], Some(line), text, file, &mut buf)?)
            }
            (None, EndSiteForm::Hidden(line)) => Some(own_offset(line, text, file)?),
            (Some(e), EndSiteForm::Missing) if [e.x, e.y, e.z] == [0.0; 3] => Some(DVec3::ZERO),
            // bvh_anim keeps no End Site for a root: the one it was handed went into the offset.
            (None, EndSiteForm::Missing) if ours.is_lone_root() => Some(DVec3::ZERO),
            _ => {
                return Err(mismatch(
                    file,
                    Some(ours.line),
                    format!("{} has an End Site to only one reader", ours.name),
                ));
            }
        };
        joints.push(Joint {
            name: ours.name.clone(),
            parent: ours.parent,
            offset: match ours.offset_line {
                Some(line) if ours.is_lone_root() => own_offset(line, text, file)?,
                _ => {
                    let o = data.offset();
                    offset([o.x, o.y, o.z], ours.offset_line, text, file, &mut buf)?
                }
            },
            channels: ours.channels.clone().unwrap_or_default(),
            end_site,
        });
    }
    if next_index != scan.channel_count {
        return Err(mismatch(
            file,
            None,
            format!(
                "bvh_anim counts {next_index} channels, the validator {}",
                scan.channel_count
            ),
        ));
    }
    Ok((joints, indices))
}

/// Checks bvh_anim's joint `i` against ours (name, parent, channels, channels numbered from
/// `next_index` in file order) and returns the motion-row index of each of its channels.
fn check_joint(
    i: usize,
    ours: &ScanJoint,
    data: &bvh_anim::JointData,
    next_index: &mut usize,
    file: &str,
) -> Result<Vec<usize>, BvhError> {
    let at = Some(ours.line);
    let short_name = bvh_tokens(&ours.name).next().unwrap_or("");
    if data.name().as_bytes() != short_name.as_bytes() {
        return Err(mismatch(
            file,
            at,
            format!(
                "joint {i} is `{}` to bvh_anim, `{}` to the validator",
                data.name(),
                ours.name
            ),
        ));
    }
    if data.parent_index() != ours.parent {
        return Err(mismatch(
            file,
            at,
            format!(
                "joint {} has parent {:?} to bvh_anim, {:?} to the validator",
                ours.name,
                data.parent_index(),
                ours.parent
            ),
        ));
    }
    let their_channels: Vec<Channel> = data
        .channels()
        .iter()
        .map(|c| to_channel(c.channel_type()))
        .collect();
    if their_channels != ours.channels.clone().unwrap_or_default() {
        return Err(mismatch(
            file,
            at,
            format!("the channels of {} differ", ours.name),
        ));
    }
    let mut idx = Vec::with_capacity(their_channels.len());
    for c in data.channels() {
        if c.motion_index() != *next_index {
            return Err(mismatch(
                file,
                at,
                format!(
                    "the channels of {} are not numbered in file order",
                    ours.name
                ),
            ));
        }
        idx.push(*next_index);
        *next_index += 1;
    }
    Ok(idx)
}

/// One pose per bvh_anim frame, refusing a row of the wrong length (a mismatch) or with a value
/// that is not finite (an `f32` overflow, named by its line).
fn convert_poses(
    bvh: &bvh_anim::Bvh,
    skeleton: &Skeleton,
    indices: &[Vec<usize>],
    scan: &Scan,
    text: &str,
    file: &str,
) -> Result<Vec<Pose>, BvhError> {
    let mut buf = String::new();
    let mut poses = Vec::with_capacity(scan.rows);
    let mut angles = Vec::with_capacity(6);
    let mut axes = Vec::with_capacity(6);
    for (f, frame) in bvh.frames().enumerate() {
        let values = frame.as_slice();
        if values.len() != scan.channel_count {
            return Err(mismatch(
                file,
                None,
                format!("frame {f} has {} values in bvh_anim", values.len()),
            ));
        }
        // The numerals were checked, so only an f32 overflow (1e39 reads as infinity) or a
        // value past the bound is left.
        if let Some(k) = values.iter().position(|v| !in_bounds(f64::from(*v))) {
            let line = row_line(text, scan, f);
            let token = words(line_text(text, line)).nth(k).unwrap_or("");
            return Err(bad_value(file, line, k, token));
        }
        let mut translations = Vec::with_capacity(skeleton.len());
        let mut rotations = Vec::with_capacity(skeleton.len());
        for (joint, idx) in skeleton.joints().iter().zip(indices) {
            let mut translation = joint.offset;
            angles.clear();
            axes.clear();
            for (channel, &k) in joint.channels.iter().zip(idx) {
                let v = widen(values[k], &mut buf);
                match channel.kind {
                    ChannelKind::Position => translation[channel.axis.index()] = v,
                    ChannelKind::Rotation => {
                        axes.push(channel.axis);
                        angles.push(v.to_radians());
                    }
                }
            }
            translations.push(translation);
            rotations.push(rotation::quat_from_channels(&axes, &angles));
        }
        poses.push(Pose {
            translations,
            rotations,
        });
    }
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{SMALL, close, deg, err, ok, with_line};
    use super::*;

    #[test]
    fn loads_the_small_file() {
        let loaded = ok(SMALL);
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        let m = &loaded.motion;
        assert_eq!(m.frame_time_secs(), 0.0333333);
        assert_eq!(m.len_frames(), 2);
        let s = m.skeleton();
        assert_eq!(s.len(), 2);
        let (hips, chest) = (&s.joints()[0], &s.joints()[1]);
        assert_eq!((hips.name.as_str(), hips.parent), ("Hips", None));
        assert_eq!((chest.name.as_str(), chest.parent), ("Chest", Some(0)));
        assert_eq!(hips.end_site, None);
        assert_eq!(chest.end_site, Some(DVec3::new(0.0, 5.0, 0.0)));
        assert_eq!(chest.offset, DVec3::new(0.0, 10.0, 0.0));
        assert_eq!(
            chest.rotation_axes(),
            [Axis::Z, Axis::X, Axis::Y],
            "channel order kept"
        );
        let p = &m.poses()[0];
        // Position channels replace the root's offset; the chest has none, so it keeps its offset.
        assert_eq!(p.translations[0], DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(p.translations[1], DVec3::new(0.0, 10.0, 0.0));
        assert!(close(
            p.rotations[0],
            deg(&[Axis::Z, Axis::Y, Axis::X], &[10.0, 20.0, 30.0])
        ));
        assert!(close(
            p.rotations[1],
            deg(&[Axis::Z, Axis::X, Axis::Y], &[40.0, 50.0, 60.0])
        ));
        let p = &m.poses()[1];
        assert!(close(p.rotations[1], deg(&[Axis::Y], &[90.0])));
    }

    #[test]
    fn six_channel_joints_replace_their_offset() {
        let text = with_line(
            9,
            "\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        )
        .replace(
            "1 2 3 10 20 30 40 50 60",
            "1 2 3 10 20 30 0.5 93.9241 -3 40 50 60",
        )
        .replace("4 5 6 0 0 0 0 0 90", "4 5 6 0 0 0 1.2e-05 94 -3 0 0 90");
        let m = ok(&text).motion;
        let chest = &m.skeleton().joints()[1];
        assert!(chest.has_position_channels());
        assert_eq!(m.poses()[0].translations[1], DVec3::new(0.5, 93.9241, -3.0));
        assert_eq!(
            m.poses()[1].translations[1],
            DVec3::new(1.2e-05, 94.0, -3.0)
        );
        assert!(close(
            m.poses()[0].rotations[1],
            deg(&[Axis::Z, Axis::X, Axis::Y], &[40.0, 50.0, 60.0])
        ));
        // The world position of the chest is the root position plus the channel values: adding
        // the OFFSET as well would double the bone.
        let world = m.poses()[1].world_positions(m.skeleton());
        assert!((world[1] - DVec3::new(4.0 + 1.2e-05, 5.0 + 94.0, 6.0 - 3.0)).length() < 1e-9);
    }

    #[test]
    fn tolerated_spellings_load() {
        let crlf = SMALL.replace('\n', "\r\n");
        let tab = with_line(17, "Frames:\t2");
        let no_zero = with_line(18, "Frame Time: .0083333");
        let exponent = with_line(20, "4 5 6 0 0 0 1.2e-05 -3.5E+01 90");
        let bom = format!("\u{feff}{SMALL}");
        let colon = with_line(6, "\tJOINT mixamorig:Chest");
        for text in [&crlf, &tab, &no_zero, &exponent, &bom, &colon] {
            let loaded = ok(text);
            assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
            assert_eq!(loaded.motion.len_frames(), 2);
        }
        assert_eq!(ok(&no_zero).motion.frame_time_secs(), 0.0083333);
        assert_eq!(
            ok(&colon).motion.skeleton().joints()[1].name,
            "mixamorig:Chest"
        );
        let q = ok(&exponent).motion.poses()[1].rotations[1];
        assert!(close(
            q,
            deg(&[Axis::Z, Axis::X, Axis::Y], &[1.2e-05, -35.0, 90.0])
        ));
    }

    #[test]
    fn every_spelling_of_a_numeral_reaches_bvh_anim_and_loads() {
        // Rust's grammar takes these, so the validator passes them on: bvh_anim must read them
        // too, or the file would be refused where the old loader took it.
        let text = with_line(20, "4. +5 -.5E+1 0 0 0 0e0 1E-0 90");
        let motion = ok(&text).motion;
        let p = &motion.poses()[1];
        assert_eq!(p.translations[0], DVec3::new(4.0, 5.0, -5.0));
        assert!(close(
            p.rotations[1],
            deg(&[Axis::Z, Axis::X, Axis::Y], &[0.0, 1.0, 90.0])
        ));
        for bad in [
            "4 5 6 0 0 0 0 . 90",
            "4 5 6 0 0 0 0 1e 90",
            "4 5 6 0 0 0 0 +-1 90",
        ] {
            let e = err(with_line(20, bad));
            assert!(
                matches!(
                    e,
                    BvhError::BadValue {
                        line: 20,
                        index: 8,
                        ..
                    }
                ),
                "{bad}: {e}"
            );
        }
        // An f32 overflow is caught after bvh_anim has read it, and named as before.
        let e = err(with_line(20, "4 5 6 0 0 0 0 3.5e38 90"));
        assert_eq!(
            e.to_string(),
            "t.bvh:20: value 8 `3.5e38` is not a number from -1e9 to 1e9"
        );
        let e = err(with_line(12, "\t\t\tOFFSET 0 -1e39 0"));
        assert_eq!(
            e.to_string(),
            "t.bvh:12: OFFSET value `-1e39` is not a number from -1e9 to 1e9"
        );
    }

    #[test]
    fn frames_count_disagreeing_with_rows_warns_and_uses_the_rows() {
        for count in ["5", "1", "0", "4000000000", "18446744073709551615"] {
            let loaded = ok(&with_line(17, &format!("Frames: {count}")));
            assert_eq!(loaded.motion.len_frames(), 2);
            assert_eq!(loaded.warnings.len(), 1);
            assert!(
                loaded.warnings[0].starts_with("t.bvh:17: "),
                "{:?}",
                loaded.warnings
            );
        }
    }

    #[test]
    fn a_truncated_final_row_is_dropped_with_a_warning() {
        let loaded = ok(&with_line(20, "4 5 6 0 0"));
        assert_eq!(loaded.motion.len_frames(), 1);
        // One warning for the row, one for the Frames count it no longer matches.
        assert_eq!(loaded.warnings.len(), 2, "{:?}", loaded.warnings);
        assert!(
            loaded.warnings[0].starts_with("t.bvh:20: "),
            "{:?}",
            loaded.warnings
        );
        assert!(
            loaded.warnings[1].starts_with("t.bvh:17: "),
            "{:?}",
            loaded.warnings
        );
        // Trailing blank lines do not make it any less final; no trailing newline either.
        let loaded = ok(&(with_line(20, "4 5 6 0 0") + "\n\n  \n"));
        assert_eq!(loaded.motion.len_frames(), 1);
        let cut = &SMALL[..SMALL.len() - 5];
        assert_eq!(ok(cut).motion.len_frames(), 1);
    }

    #[test]
    fn a_repeated_joint_name_loads_with_a_warning() {
        let loaded = ok(&with_line(6, "\tJOINT Hips"));
        assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
        assert!(
            loaded.warnings[0].starts_with("t.bvh:6: "),
            "{:?}",
            loaded.warnings
        );
    }

    #[test]
    fn overlong_number_tokens_are_refused() {
        let long = format!("0.{}1", "0".repeat(70));
        let e = err(with_line(19, &format!("1 2 3 {long} 20 30 40 50 60")));
        assert!(
            matches!(
                e,
                BvhError::BadValue {
                    line: 19,
                    index: 4,
                    ..
                }
            ),
            "{e}"
        );
        let e = err(with_line(8, &format!("\t\tOFFSET 0 {long} 0")));
        assert_eq!(e.line(), Some(8), "{e}");
    }

    fn line_of(e: &BvhError) -> Option<usize> {
        e.line()
    }

    #[test]
    fn channel_count_errors_name_the_line() {
        let e = err(with_line(9, "\t\tCHANNELS 3 Zrotation Xrotation"));
        assert_eq!(e.to_string(), "t.bvh:9: CHANNELS says 3 but lists 2 names");
        for bad in [
            "\t\tCHANNELS 2 Zrotation Xrotation",
            "\t\tCHANNELS 3 Zrotation Zrotation Xrotation",
            "\t\tCHANNELS 3 Zrotation Xrotation Wrotation",
            "\t\tCHANNELS 6 Xposition Xposition Zposition Zrotation Xrotation Yrotation",
            "\t\tCHANNELS 6 Xposition Yposition Zrotation Zrotation Xrotation Yrotation",
            "\t\tCHANNELS x Zrotation Xrotation Yrotation",
            "\t\tCHANNELS 4000000000",
            "\t\tCHANNELS",
        ] {
            let e = err(with_line(9, bad));
            assert_eq!(line_of(&e), Some(9), "{bad}: {e}");
        }
        let e = err(with_line(9, "\t\tCHANNELS 4000000000"));
        assert!(
            matches!(
                e,
                BvhError::ChannelCount {
                    declared: 4_000_000_000,
                    listed: 0,
                    ..
                }
            ),
            "{e}"
        );
        let e = err(with_line(9, "\t\tCHANNELS 2 Zrotation Xrotation"));
        assert!(matches!(e, BvhError::BadChannels { .. }), "{e}");
    }

    #[test]
    fn hierarchy_errors_name_the_line() {
        let cases: Vec<(String, usize)> = vec![
            (with_line(2, "ROOT"), 2),
            (with_line(6, "\tJOINT"), 6),
            (with_line(6, "\tJOINT :"), 6),
            (with_line(10, "\t\tEnd"), 10),
            (with_line(10, "\t\tEnd Sight"), 10),
            (with_line(8, "\t\tOFFSET 0 10"), 8),
            (with_line(8, "\t\tOFFSET 0 nan 0"), 8),
            (with_line(8, "\t\tOFFSET 0 1e999 0"), 8),
            (with_line(8, "\t\tSTUFF 0 1 0"), 8),
            (with_line(7, "\t"), 8),
            (with_line(13, "\t\t}}"), 13),
            (with_line(16, "\t}"), 16),
            (with_line(16, "HIERARCHY"), 16),
            (SMALL.replace("MOTION", "}\nMOTION"), 16),
            // An End Site beside a child is fine; the JOINT without its `{` is not.
            (with_line(14, "\tJOINT Other"), 15),
            (with_line(1, "HIERARCH"), 1),
            (
                SMALL.replace("ROOT Hips", "ROOT Hips\n{\nOFFSET 0 0 0\n}\nROOT Two"),
                6,
            ),
            (
                SMALL.replace("\tOFFSET 0 0 0\n", "\tOFFSET 0 0 0\n\tOFFSET 0 0 0\n"),
                5,
            ),
            (SMALL.replace("\t\tOFFSET 0 10 0\n", ""), 13),
        ];
        for (text, line) in cases {
            let e = err(&text);
            assert_eq!(line_of(&e), Some(line), "{e}\n{text}");
        }
        let e = err(SMALL.replace("MOTION", "HIERARCHY\nMOTION"));
        assert!(e.to_string().contains("second HIERARCHY"), "{e}");
    }

    #[test]
    fn motion_header_errors_name_the_line() {
        for (n, text) in [
            (17, "Frames: abc"),
            (17, "Frames: -1"),
            (17, "Frames: 99999999999999999999999"),
            (17, "Frame: 2"),
            (18, "Frame Time: 0"),
            (18, "Frame Time: -1"),
            (18, "Frame Time: nan"),
            (18, "Frame Time: inf"),
            (18, "Frame Time: soon"),
            (18, "Frame Time"),
            (16, "MOTIONS"),
        ] {
            let e = err(with_line(n, text));
            assert_eq!(line_of(&e), Some(n), "{text}: {e}");
        }
        let e = err(with_line(18, "Frame Time: 0"));
        assert!(matches!(e, BvhError::BadFrameTime { .. }), "{e}");
        let e = err(with_line(18, "Frame Time: -1"));
        assert!(matches!(e, BvhError::BadFrameTime { .. }), "{e}");
    }

    #[test]
    fn motion_value_errors_name_the_line() {
        for (n, text, index) in [
            (20, "4 5 6 0 0 0 0 nan 90", Some(8)),
            (20, "4 5 6 0 0 0 0 NaN 90", Some(8)),
            (19, "1 2 3 inf 20 30 40 50 60", Some(4)),
            (19, "1 2 3 1e999 20 30 40 50 60", Some(4)),
            (19, "1 2 3 1e39 20 30 40 50 60", Some(4)),
            (19, "1 2 3 -0.0.1 20 30 40 50 60", Some(4)),
            (19, "1 2 3 x 20 30 40 50 60", Some(4)),
            (19, "1 2 3 10 20 30 40 50 60 70", None),
            (19, "1 2 3 10 20 30 40 50", None),
        ] {
            let e = err(with_line(n, text));
            assert_eq!(line_of(&e), Some(n), "{text}: {e}");
            if let Some(i) = index {
                assert!(
                    matches!(e, BvhError::BadValue { index, .. } if index == i),
                    "{e}"
                );
            } else {
                assert!(matches!(e, BvhError::RowLength { .. }), "{e}");
            }
        }
    }

    #[test]
    fn non_utf8_names_the_line_of_the_first_bad_byte() {
        let mut bytes = SMALL.as_bytes().to_vec();
        let at = SMALL.find("0 5 0").unwrap();
        bytes.insert(at, 0xFF);
        let e = err(&bytes);
        assert!(
            matches!(
                e,
                BvhError::NotUtf8 {
                    line: 12,
                    byte: 0xFF,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn empty_and_truncated_files_are_errors() {
        assert_eq!(line_of(&err("")), Some(1));
        assert_eq!(line_of(&err("\n\n")), Some(1));
        let cut: String = SMALL.lines().take(10).collect::<Vec<_>>().join("\n");
        assert_eq!(line_of(&err(&cut)), Some(10));
        let cut: String = SMALL.lines().take(17).collect::<Vec<_>>().join("\n");
        assert_eq!(line_of(&err(&cut)), Some(17));
    }

    #[test]
    fn depth_and_joint_count_are_capped() {
        let mut deep = String::from(
            "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n",
        );
        for i in 0..300 {
            deep.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n"));
        }
        let e = err(&deep);
        assert!(matches!(e, BvhError::TooDeep { .. }), "{e}");
        // The root is depth 1, so the 256th JOINT's `{` (3 lines per joint) goes too deep.
        assert_eq!(line_of(&e), Some(5 + 3 * 255 + 2));

        let mut wide = String::from(
            "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n",
        );
        for i in 0..MAX_JOINTS {
            wide.push_str(&format!(
                "JOINT j{i}\n{{\nOFFSET 0 1 0\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n"
            ));
        }
        let e = err(&wide);
        assert!(matches!(e, BvhError::TooManyJoints { .. }), "{e}");
        assert_eq!(line_of(&e), Some(5 + 8 * (MAX_JOINTS - 1) + 1));
    }

    #[test]
    fn an_end_site_under_the_root_is_its_tip_and_a_lone_root_loads() {
        // A one-joint skeleton (a prop, a camera), with and without an End Site: bvh_anim would
        // write the End Site over the root's offset, or drop the root.
        let lone = "HIERARCHY\nROOT r\n{\nOFFSET 1 2 3\nCHANNELS 3 Xrotation Yrotation Zrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n10 20 30\n";
        let bare = lone.replace("End Site\n{\nOFFSET 0 1 0\n}\n", "");
        for (text, tip) in [(lone, DVec3::new(0.0, 1.0, 0.0)), (&bare, DVec3::ZERO)] {
            let m = ok(text).motion;
            let root = &m.skeleton().joints()[0];
            assert_eq!(
                (root.offset, root.end_site),
                (DVec3::new(1.0, 2.0, 3.0), Some(tip))
            );
            assert!(close(
                m.poses()[0].rotations[0],
                deg(&[Axis::X, Axis::Y, Axis::Z], &[10.0, 20.0, 30.0])
            ));
            let mut out = Vec::new();
            super::super::write(&m, &mut out).unwrap();
            let back = parse(&out, "back.bvh").unwrap().motion;
            assert_eq!(back.skeleton().joints(), m.skeleton().joints());
        }
        // An End Site under a root with children is the root's tip; the children are kept.
        let text = SMALL.replace(
            "\tJOINT Chest",
            "\tEnd Site\n\t{\n\tOFFSET 0 -2 0\n\t}\n\tJOINT Chest",
        );
        let m = ok(&text).motion;
        let joints = m.skeleton().joints();
        assert_eq!(joints[0].offset, DVec3::ZERO);
        assert_eq!(joints[0].end_site, Some(DVec3::new(0.0, -2.0, 0.0)));
        assert_eq!(joints[1].end_site, Some(DVec3::new(0.0, 5.0, 0.0)));
        // A hierarchy without channels has nothing to read.
        let e = err(
            "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nJOINT a\n{\nOFFSET 0 1 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n",
        );
        assert!(e.to_string().contains("no channels"), "{e}");
    }

    #[test]
    fn errors_display_file_and_line() {
        let e = err(with_line(19, "1 2 3 nan 20 30 40 50 60"));
        assert_eq!(
            e.to_string(),
            "t.bvh:19: value 4 `nan` is not a number from -1e9 to 1e9"
        );
        assert_eq!(e.file(), "t.bvh");
        let e = err(with_line(18, "Frame Time: -1"));
        assert_eq!(
            e.to_string(),
            "t.bvh:18: Frame Time -1 is not a number of seconds from 0.00001 to 60"
        );
    }

    #[test]
    fn frame_times_outside_the_bounds_are_refused_by_line() {
        for bad in ["1e9", "61", "1e-6", "1e-62", "0.000009999"] {
            let e = err(with_line(18, &format!("Frame Time: {bad}")));
            assert!(
                matches!(e, BvhError::BadFrameTime { line: 18, .. }),
                "{bad}: {e}"
            );
            assert!(e.to_string().contains("from 0.00001 to 60"), "{e}");
        }
        for good in ["0.00001", "60", "1", "0.0083333"] {
            let m = ok(&with_line(18, &format!("Frame Time: {good}"))).motion;
            assert_eq!(m.frame_time_secs(), good.parse::<f64>().unwrap());
        }
    }

    #[test]
    fn control_characters_in_names_are_refused_and_escaped_in_the_message() {
        for name in [
            "Ch\u{1b}]0;pwned\u{7}est",
            "Ch\0est",
            "Che\u{202e}ts",
            "A\u{85}B",
        ] {
            let e = err(with_line(6, &format!("\tJOINT {name}")));
            let shown = e.to_string();
            assert_eq!(e.line(), Some(6), "{shown}");
            assert!(
                !shown.chars().any(crate::files::is_unprintable),
                "{shown:?} prints a control character"
            );
            assert!(shown.contains("\\u{"), "{shown}");
        }
        // Tokens quoted from elsewhere in the file are escaped too.
        let e = err(with_line(19, "1 2 3 \u{1b}[2J 20 30 40 50 60"));
        assert!(!e.to_string().contains('\u{1b}'), "{e}");
    }

    #[test]
    fn an_armature_template_has_a_skeleton_but_no_motion() {
        let template: String = SMALL.lines().take(18).map(|l| format!("{l}\n")).collect();
        let template = template.replace("Frames: 2", "Frames: 0");
        let e = err(&template);
        assert!(
            e.to_string()
                .contains("has a skeleton (2 joints) but no motion"),
            "{e}"
        );
    }

    /// A wrist with a prop beside its End Site, as Xsens MVN writes it, End Site first or last.
    fn prop_file(end_site_first: bool) -> String {
        let end_site = "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 4 0.5\n\t\t}\n";
        let prop = "\t\tJOINT Prop\n\t\t{\n\t\t\tOFFSET 1 2 3\n\t\t\tCHANNELS 3 \
                    Zrotation Xrotation Yrotation\n\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 \
                    1 0\n\t\t\t}\n\t\t}\n";
        let (a, b) = if end_site_first {
            (end_site, prop)
        } else {
            (prop, end_site)
        };
        format!(
            "HIERARCHY\nROOT Hips\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition \
             Zposition Zrotation Yrotation Xrotation\n\tJOINT Wrist\n\t{{\n\t\tOFFSET 0 10 \
             0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n{a}{b}\t}}\n\tJOINT Head\n\t{{\n\
             \t\tOFFSET 0 -3 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\
             \t\t{{\n\t\t\tOFFSET 0 2 0\n\t\t}}\n\t}}\n}}\nMOTION\nFrames: 2\nFrame Time: \
             0.01\n1 2 3 0 0 0 10 20 30 40 50 60 1 2 3\n4 5 6 0 0 0 0 0 90 0 0 0 7 8 9\n"
        )
    }

    #[test]
    fn an_end_site_beside_a_child_joint_is_kept_with_the_child() {
        for first in [true, false] {
            let m = ok(&prop_file(first)).motion;
            let s = m.skeleton();
            let names: Vec<&str> = s.joints().iter().map(|j| j.name.as_str()).collect();
            assert_eq!(names, ["Hips", "Wrist", "Prop", "Head"], "{first}");
            let parents: Vec<_> = s.joints().iter().map(|j| j.parent).collect();
            assert_eq!(parents, [None, Some(0), Some(1), Some(0)]);
            assert_eq!(s.joints()[1].end_site, Some(DVec3::new(0.0, 4.0, 0.5)));
            assert_eq!(s.joints()[2].offset, DVec3::new(1.0, 2.0, 3.0));
            assert_eq!(s.joints()[2].end_site, Some(DVec3::new(0.0, 1.0, 0.0)));
            assert_eq!(s.joints()[3].offset, DVec3::new(0.0, -3.0, 0.0));
            // The values after the prop belong to the head, not to a misplaced joint.
            assert!(close(
                m.poses()[1].rotations[3],
                deg(&[Axis::Z, Axis::X, Axis::Y], &[7.0, 8.0, 9.0])
            ));
            // A round trip keeps the End Site and the child.
            let mut out = Vec::new();
            super::super::write(&m, &mut out).unwrap();
            let back = parse(&out, "back.bvh").unwrap().motion;
            assert_eq!(back.skeleton().joints(), s.joints());
        }
        // A bad number in the hidden End Site is still named by its line.
        let bad = prop_file(true).replace("OFFSET 0 4 0.5", "OFFSET 0 4e39 0.5");
        let e = err(&bad);
        assert_eq!(e.line(), Some(12), "{e}");
        let twice = prop_file(true).replace(
            "\t\tJOINT Prop",
            "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 0 0\n\t\t}\n\t\tJOINT Prop",
        );
        assert!(err(&twice).to_string().contains("a second End Site"));
    }

    #[test]
    fn a_leaf_joint_without_an_end_site_gets_a_zero_tip() {
        // The chest's End Site removed: lines 10 to 13.
        let text: String = SMALL
            .lines()
            .enumerate()
            .filter(|(i, _)| !(9..13).contains(i))
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        let m = ok(&text).motion;
        let chest = &m.skeleton().joints()[1];
        assert_eq!(chest.end_site, Some(DVec3::ZERO));
        assert_eq!(chest.offset, DVec3::new(0.0, 10.0, 0.0));
        assert!(close(
            m.poses()[0].rotations[1],
            deg(&[Axis::Z, Axis::X, Axis::Y], &[40.0, 50.0, 60.0])
        ));
        let mut out = Vec::new();
        super::super::write(&m, &mut out).unwrap();
        let back = parse(&out, "back.bvh").unwrap().motion;
        assert_eq!(back.skeleton().joints(), m.skeleton().joints());
        // Lines after the inserted End Site are still named as in the file: the second row is
        // line 16 of this text.
        let bad = text.replace("4 5 6 0 0 0 0 0 90", "4 5 6 0 0 0 0 3.5e38 90");
        let e = err(&bad);
        assert_eq!(e.line(), Some(16), "{e}");
        // Two leaves in a row, and a leaf before a sibling with children.
        let two = SMALL.replace(
            "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n",
            "\t\tJOINT A\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t\tJOINT B\n\t\t{\n\t\t\tOFFSET 0 2 0\n\t\t}\n",
        );
        let m = ok(&two).motion;
        let parents: Vec<_> = m.skeleton().joints().iter().map(|j| j.parent).collect();
        assert_eq!(parents, [None, Some(0), Some(1), Some(1)]);
        assert_eq!(m.skeleton().joints()[3].offset, DVec3::new(0.0, 2.0, 0.0));
    }

    #[test]
    fn a_one_frame_file_loads() {
        let one: String = SMALL.lines().take(19).map(|l| format!("{l}\n")).collect();
        let loaded = ok(&one);
        assert_eq!(loaded.motion.len_frames(), 1);
    }

    #[test]
    fn poses_that_would_not_fit_in_memory_are_refused() {
        // 24 million rows of a two-joint skeleton (a 150 MB file) would take 4 GiB.
        let e = check_pose_memory(24_500_000, 2, MAX_POSE_BYTES, "t.bvh").unwrap_err();
        assert!(matches!(e, BvhError::TooManyFrames { .. }), "{e}");
        assert!(
            e.to_string()
                .starts_with("t.bvh: 24500000 frames of 2 joints"),
            "{e}"
        );
        // An hour of a 31-joint capture at 120 fps fits.
        assert!(check_pose_memory(432_000, 31, MAX_POSE_BYTES, "t.bvh").is_ok());
    }
}
