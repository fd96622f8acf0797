//! Frame sources: a folder of image files (or the files a pattern such as `frames/*.png`
//! matches), or a YUV4MPEG2 stream.
//!
//! Both decode one frame at a time as they are iterated, so memory does not grow with the length of
//! the sequence, and both yield `Result<GrayImage, TrackError>` for [`crate::track_frames`].

use std::cmp::Ordering;
use std::fs;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use crate::{GrayImage, TrackError};

/// Largest frame (in pixels) a stream may declare: 2^28, refused before anything is allocated.
pub const MAX_PIXELS: u64 = 1 << 28;
/// Largest width or height (the limit of the tracks file).
pub const MAX_SIDE: u32 = 1 << 16;

/// Decode an image file (PNG, JPEG; the format guessed from its bytes); errors name the file.
pub(crate) fn decode_image(path: &Path) -> Result<image::DynamicImage, TrackError> {
    let file = path.display().to_string();
    let reader = image::ImageReader::open(path).map_err(|e| TrackError::io(&file, e))?;
    let reader = reader
        .with_guessed_format()
        .map_err(|e| TrackError::io(&file, e))?;
    reader.decode().map_err(|e| TrackError::Decode {
        file,
        message: e.to_string(),
    })
}

/// Compare two file names in natural order: runs of digits compare by value (`frame9` before
/// `frame10`), the rest character by character; equal-valued names fall back to plain order.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    loop {
        match (x.first(), y.first()) {
            (None, None) => return a.cmp(b),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(c), Some(d)) if c.is_ascii_digit() && d.is_ascii_digit() => {
                let dx = x.iter().take_while(|c| c.is_ascii_digit()).count();
                let dy = y.iter().take_while(|c| c.is_ascii_digit()).count();
                let (nx, ny) = (&x[..dx], &y[..dy]);
                let tx = trim_zeros(nx);
                let ty = trim_zeros(ny);
                let o = tx.len().cmp(&ty.len()).then_with(|| tx.cmp(ty));
                if o != Ordering::Equal {
                    return o;
                }
                x = &x[dx..];
                y = &y[dy..];
            }
            (Some(c), Some(d)) => {
                if c != d {
                    return c.cmp(d);
                }
                x = &x[1..];
                y = &y[1..];
            }
        }
    }
}

fn trim_zeros(d: &[u8]) -> &[u8] {
    let z = d.iter().take_while(|&&c| c == b'0').count();
    &d[z..]
}

/// Whether a file name has an extension the folder source reads (png, jpg, jpeg; any case).
pub fn is_frame_file(name: &str) -> bool {
    let Some((stem, ext)) = name.rsplit_once('.') else {
        return false;
    };
    !stem.is_empty()
        && ["png", "jpg", "jpeg"]
            .iter()
            .any(|e| ext.eq_ignore_ascii_case(e))
}

/// Whether `text` is a file-name pattern (it has a `*` or a `?`) rather than a plain path.
pub fn is_pattern(text: &str) -> bool {
    text.contains(['*', '?'])
}

/// Whether the file name `name` matches `pattern`: `*` matches any run of characters (none
/// included), `?` exactly one character, every other character itself (case-sensitive). As in a
/// shell, a wildcard does not match a leading `.` (hidden files), which only a pattern starting
/// with `.` matches.
pub fn pattern_matches(pattern: &str, name: &str) -> bool {
    if name.starts_with('.') && !pattern.starts_with('.') {
        return false;
    }
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // Iterative matching with one backtracking point: the last `*` and where it started.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || (p[i] != '*' && p[i] == n[j])) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            // Let the last `*` take one more character.
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// The image files of a folder, in natural order, decoded lazily one at a time.
///
/// Files whose names end in `.png`, `.jpg` or `.jpeg` (any case) are frames; other files,
/// sub-folders and hidden files (names starting with `.`) are ignored. Every frame must have the
/// size of the first one. [`FolderSource::open_pattern`] takes the frames a file-name pattern
/// matches instead of a whole folder.
#[derive(Debug)]
pub struct FolderSource {
    dir: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    size: Option<(u32, u32)>,
}

impl FolderSource {
    /// List the frames of `dir` (nothing is decoded yet). Fails when the folder cannot be read or
    /// holds no frame.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, TrackError> {
        let dir = dir.as_ref().to_path_buf();
        let files = list_frames(&dir, &dir, |name| !name.starts_with('.'))?;
        if files.is_empty() {
            return Err(TrackError::EmptyFolder {
                dir: dir.display().to_string(),
            });
        }
        Ok(FolderSource {
            dir,
            files,
            next: 0,
            size: None,
        })
    }

    /// The frames a pattern matches: `pattern` is a path whose last component has wildcards (`*`,
    /// `?`, see [`pattern_matches`]), e.g. `frames/*.png` or `clip/frame_0??.jpg`; the matching
    /// PNG and JPEG files of that folder, in natural order. Fails when the folder cannot be read,
    /// when a wildcard is in a folder name, or when nothing matches.
    pub fn open_pattern(pattern: &str) -> Result<Self, TrackError> {
        let bad = |problem: &str| TrackError::Pattern {
            pattern: pattern.to_string(),
            problem: problem.to_string(),
        };
        let path = Path::new(pattern);
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| is_pattern(n))
            .ok_or_else(|| bad("the wildcards (`*`, `?`) must be in the file name"))?;
        let parent = path.parent().unwrap_or(Path::new(""));
        if is_pattern(&parent.to_string_lossy()) {
            return Err(bad(
                "wildcards (`*`, `?`) are allowed in the file name only, not in folder names",
            ));
        }
        let dir = if parent.as_os_str().is_empty() {
            Path::new(".")
        } else {
            parent
        };
        let files = list_frames(dir, parent, |n| pattern_matches(&name, n))?;
        if files.is_empty() {
            return Err(bad("no PNG or JPEG file matches"));
        }
        Ok(FolderSource {
            dir: dir.to_path_buf(),
            files,
            next: 0,
            size: None,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// The frame files, in the order they are read.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.files.len()
    }
    /// Always false (an empty folder is refused by [`FolderSource::open`]).
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Size of the frames, read from the first file's header (without decoding it).
    pub fn dimensions(&self) -> Result<(u32, u32), TrackError> {
        let first = &self.files[0];
        let reader =
            image::ImageReader::open(first).map_err(|e| TrackError::io(first.display(), e))?;
        let reader = reader
            .with_guessed_format()
            .map_err(|e| TrackError::io(first.display(), e))?;
        reader.into_dimensions().map_err(|e| TrackError::Decode {
            file: first.display().to_string(),
            message: e.to_string(),
        })
    }

    fn decode(&mut self, path: &Path) -> Result<GrayImage, TrackError> {
        let file = path.display().to_string();
        let img = decode_image(path)?;
        let (w, h) = (img.width(), img.height());
        match self.size {
            None => self.size = Some((w, h)),
            Some((ew, eh)) if (ew, eh) != (w, h) => {
                return Err(TrackError::FrameSize {
                    file,
                    width: w,
                    height: h,
                    expected_width: ew,
                    expected_height: eh,
                })
            }
            Some(_) => {}
        }
        Ok(GrayImage::from_dynamic(&img))
    }
}

impl Iterator for FolderSource {
    type Item = Result<GrayImage, TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        let path = self.files.get(self.next)?.clone();
        self.next += 1;
        let r = self.decode(&path);
        if r.is_err() {
            // Stop after an error: the sequence is broken.
            self.next = self.files.len();
        }
        Some(r)
    }
}

/// The frame files of `dir` whose names pass `keep`, as paths under `prefix`, in natural order.
fn list_frames(
    dir: &Path,
    prefix: &Path,
    keep: impl Fn(&str) -> bool,
) -> Result<Vec<PathBuf>, TrackError> {
    let entries = fs::read_dir(dir).map_err(|e| TrackError::io(dir.display(), e))?;
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| TrackError::io(dir.display(), e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !keep(&name) || !is_frame_file(&name) {
            continue;
        }
        let path = prefix.join(&name);
        // Follows symbolic links; a sub-folder named like an image is not a frame.
        if fs::metadata(&path).map(|m| m.is_file()).unwrap_or(false) {
            files.push((name, path));
        }
    }
    files.sort_by(|a, b| natural_cmp(&a.0, &b.0));
    Ok(files.into_iter().map(|f| f.1).collect())
}

/// Chroma layout of a YUV4MPEG2 stream (only the Y plane is used).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chroma {
    /// 4:2:0 (`C420jpeg`, `C420paldv`, `C420`, `C420mpeg2`; the default).
    C420,
    /// 4:2:2.
    C422,
    /// 4:4:4.
    C444,
    /// 4:4:4 with an alpha plane.
    C444Alpha,
    /// Luma only.
    Mono,
}

impl Chroma {
    fn parse(tag: &str) -> Option<Chroma> {
        Some(match tag {
            "420jpeg" | "420paldv" | "420" | "420mpeg2" => Chroma::C420,
            "422" => Chroma::C422,
            "444" => Chroma::C444,
            "444alpha" => Chroma::C444Alpha,
            "mono" => Chroma::Mono,
            _ => return None,
        })
    }
    /// Bytes of the planes after the Y plane.
    fn extra_bytes(self, w: u64, h: u64) -> u64 {
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        match self {
            Chroma::C420 => 2 * cw * ch,
            Chroma::C422 => 2 * cw * h,
            Chroma::C444 => 2 * w * h,
            Chroma::C444Alpha => 3 * w * h,
            Chroma::Mono => 0,
        }
    }
}

/// The stream header of a YUV4MPEG2 file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Y4mHeader {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frame rate as numerator and denominator, when given.
    pub frame_rate: Option<(u32, u32)>,
    /// Chroma layout.
    pub chroma: Chroma,
}

/// Longest header or frame-header line accepted.
const MAX_LINE: usize = 4096;

/// Reads a YUV4MPEG2 stream frame by frame (from a file, a pipe, standard input), giving each
/// frame's Y plane as a grey image.
pub struct Y4mSource<R: Read> {
    r: BufReader<R>,
    name: String,
    header: Y4mHeader,
    luma: Vec<u8>,
    skip: Vec<u8>,
    frame: u64,
    done: bool,
}

impl<R: Read> std::fmt::Debug for Y4mSource<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Y4mSource")
            .field("name", &self.name)
            .field("header", &self.header)
            .field("frame", &self.frame)
            .finish()
    }
}

/// Read one line (without its `\n`), at most `MAX_LINE` bytes. `Ok(None)` at a clean end of file.
fn read_line<R: Read>(
    r: &mut BufReader<R>,
    what: &str,
    name: &str,
) -> Result<Option<Vec<u8>>, TrackError> {
    let mut line = Vec::new();
    let n = r
        .by_ref()
        .take(MAX_LINE as u64 + 1)
        .read_until(b'\n', &mut line)
        .map_err(|e| TrackError::io(name, e))?;
    if n == 0 {
        return Ok(None);
    }
    if line.last() != Some(&b'\n') {
        if line.len() > MAX_LINE {
            return Err(TrackError::y4m(
                name,
                format!("{what} is longer than {MAX_LINE} bytes (not a YUV4MPEG2 stream?)"),
            ));
        }
        return Err(TrackError::y4m(
            name,
            format!("stream ends inside the {what}"),
        ));
    }
    line.pop();
    Ok(Some(line))
}

fn parse_ratio(v: &str) -> Option<(u32, u32)> {
    let (n, d) = v.split_once(':')?;
    Some((n.parse().ok()?, d.parse().ok()?))
}

impl<R: Read> Y4mSource<R> {
    /// Parse the stream header; `name` names the stream in errors (`<stdin>` for standard input).
    pub fn new(reader: R, name: &str) -> Result<Self, TrackError> {
        let mut r = BufReader::with_capacity(1 << 16, reader);
        let line = read_line(&mut r, "stream header", name)?
            .ok_or_else(|| TrackError::y4m(name, "empty stream (expected a YUV4MPEG2 header)"))?;
        let text = String::from_utf8_lossy(&line);
        let mut tags = text.split(' ').filter(|t| !t.is_empty());
        if tags.next() != Some("YUV4MPEG2") {
            return Err(TrackError::y4m(
                name,
                "not a YUV4MPEG2 stream (the header must start with \"YUV4MPEG2 \")",
            ));
        }
        let (mut width, mut height, mut frame_rate, mut chroma) = (None, None, None, Chroma::C420);
        for tag in tags {
            let Some(k) = tag.chars().next() else {
                continue;
            };
            let (key, val) = tag.split_at(k.len_utf8());
            let bad =
                |what: &str| TrackError::y4m(name, format!("bad {what} in the header: {tag:?}"));
            match key {
                "W" => width = Some(val.parse::<u64>().map_err(|_| bad("width"))?),
                "H" => height = Some(val.parse::<u64>().map_err(|_| bad("height"))?),
                "F" => {
                    let f = parse_ratio(val).filter(|&(n, d)| n > 0 && d > 0).ok_or_else(|| bad("frame rate"))?;
                    frame_rate = Some(f);
                }
                "C" => {
                    chroma = Chroma::parse(val).ok_or_else(|| {
                        TrackError::y4m(
                            name,
                            format!(
                                "colour space C{val} is not supported (8-bit C420jpeg, C420paldv, C420, C420mpeg2, C422, \
                                 C444, C444alpha, Cmono only)"
                            ),
                        )
                    })?
                }
                // Interlacing, aspect ratio, extensions: not needed for the Y plane.
                _ => {}
            }
        }
        let width =
            width.ok_or_else(|| TrackError::y4m(name, "the header has no width (W tag)"))?;
        let height =
            height.ok_or_else(|| TrackError::y4m(name, "the header has no height (H tag)"))?;
        if width == 0 || height == 0 {
            return Err(TrackError::y4m(
                name,
                format!("frame size {width}x{height} is empty"),
            ));
        }
        if width > MAX_SIDE as u64 || height > MAX_SIDE as u64 || width * height > MAX_PIXELS {
            return Err(TrackError::y4m(
                name,
                format!("frame size {width}x{height} is too large (at most {MAX_SIDE} per side and {MAX_PIXELS} pixels)"),
            ));
        }
        let header = Y4mHeader {
            width: width as u32,
            height: height as u32,
            frame_rate,
            chroma,
        };
        Ok(Y4mSource {
            r,
            name: name.to_string(),
            header,
            luma: Vec::new(),
            skip: Vec::new(),
            frame: 0,
            done: false,
        })
    }

    /// The stream header.
    pub fn header(&self) -> &Y4mHeader {
        &self.header
    }

    /// Frame size.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.header.width, self.header.height)
    }

    /// Read `n` bytes into `buf`; returns how many were there.
    fn fill(&mut self, n: usize, into_skip: bool) -> Result<usize, TrackError> {
        let buf = if into_skip {
            &mut self.skip
        } else {
            &mut self.luma
        };
        buf.resize(n, 0);
        let mut got = 0;
        while got < n {
            match self.r.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(TrackError::io(&self.name, e)),
            }
        }
        Ok(got)
    }

    /// The next frame's Y plane; `Ok(None)` at the end of the stream.
    pub fn read_frame(&mut self) -> Result<Option<GrayImage>, TrackError> {
        if self.done {
            return Ok(None);
        }
        let index = self.frame;
        let line = match read_line(&mut self.r, &format!("header of frame {index}"), &self.name)? {
            None => {
                self.done = true;
                return Ok(None);
            }
            Some(l) => l,
        };
        if !(line.starts_with(b"FRAME") && (line.len() == 5 || line[5] == b' ')) {
            let shown: String = String::from_utf8_lossy(&line[..line.len().min(20)]).into_owned();
            return Err(TrackError::y4m(
                &self.name,
                format!("expected a FRAME marker for frame {index}, found {shown:?}"),
            ));
        }
        let (w, h) = (self.header.width as u64, self.header.height as u64);
        let n = (w * h) as usize;
        let got = self.fill(n, false)?;
        if got < n {
            return Err(TrackError::y4m(
                &self.name,
                format!("frame {index} is truncated: {got} of {n} luma bytes"),
            ));
        }
        let mut extra = self.header.chroma.extra_bytes(w, h);
        let total_extra = extra;
        while extra > 0 {
            let k = extra.min(1 << 20) as usize;
            let got = self.fill(k, true)?;
            if got < k {
                let have = total_extra - extra + got as u64;
                return Err(TrackError::y4m(
                    &self.name,
                    format!("frame {index} is truncated: {have} of {total_extra} chroma bytes"),
                ));
            }
            extra -= k as u64;
        }
        self.frame += 1;
        GrayImage::from_u8(self.header.width, self.header.height, &self.luma).map(Some)
    }
}

impl<R: Read> Iterator for Y4mSource<R> {
    type Item = Result<GrayImage, TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.read_frame() {
            Ok(Some(f)) => Some(Ok(f)),
            Ok(None) => None,
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut v = vec![
            "frame10.png",
            "frame9.png",
            "frame1.png",
            "frame010.png",
            "a.png",
            "frame2b.png",
            "frame2a.png",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            [
                "a.png",
                "frame1.png",
                "frame2a.png",
                "frame2b.png",
                "frame9.png",
                "frame010.png",
                "frame10.png"
            ]
        );
        assert!(is_frame_file("x.PNG") && is_frame_file("y.JpEg") && is_frame_file("z.jpg"));
        assert!(!is_frame_file("x.txt") && !is_frame_file(".png") && !is_frame_file("png"));
    }

    #[test]
    fn patterns() {
        for (p, n, want) in [
            ("*.png", "frame_0001.png", true),
            ("*.png", "frame.PNG", false),
            ("frame_00??.png", "frame_0012.png", true),
            ("frame_00??.png", "frame_012.png", false),
            ("*", "", true),
            ("a*b*c", "aXbYbZc", true),
            ("a*b*c", "aXbYbZ", false),
            ("*.png", ".hidden.png", false),
            (".*.png", ".hidden.png", true),
            ("**?", "x", true),
            ("f*_1.png", "f_a_1.png", true),
            ("é?.png", "éx.png", true),
        ] {
            assert_eq!(pattern_matches(p, n), want, "{p} on {n}");
        }
        assert!(is_pattern("frames/*.png") && is_pattern("a?") && !is_pattern("frames/"));
    }

    #[test]
    fn pattern_source() {
        let d = std::env::temp_dir().join(format!("articulate-pattern-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(d.join("sub.png")).unwrap();
        for n in ["a10.png", "a9.png", "b1.png", "a1.jpg", "notes.txt"] {
            fs::write(d.join(n), b"x").unwrap();
        }
        let pat = format!("{}/a*", d.display());
        let src = FolderSource::open_pattern(&pat).unwrap();
        let names: Vec<String> = src
            .files()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a1.jpg", "a9.png", "a10.png"]);
        let none = FolderSource::open_pattern(&format!("{}/z*.png", d.display())).unwrap_err();
        assert!(
            none.to_string().contains("no PNG or JPEG file matches"),
            "{none}"
        );
        let dir_glob = FolderSource::open_pattern(&format!("{}/*/x*.png", d.display()));
        assert!(dir_glob.is_err());
        fs::remove_dir_all(&d).unwrap();
    }
}
