//! Pictures for people: the paper's Figs. 6–7 drawn on a frame. Features coloured by body (noise
//! and lost features faded), revolute joints as green dots, prismatic axes as green lines, a planned
//! push as an arrow.

use image::RgbImage;

/// Distinct body colours (background first: grey), chosen to stay apart on wood and on white.
pub const BODY_COLOURS: [[u8; 3]; 8] = [
    [160, 160, 160],
    [230, 25, 75],
    [0, 130, 200],
    [255, 225, 25],
    [145, 30, 180],
    [245, 130, 48],
    [70, 240, 240],
    [240, 50, 230],
];
/// The paper marks joints in green.
pub const JOINT_COLOUR: [u8; 3] = [0, 220, 0];
/// Colour of the planned push arrow.
pub const PUSH_COLOUR: [u8; 3] = [255, 255, 255];

/// What to draw.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Per body: its features' positions in the drawn frame.
    pub bodies: Vec<Vec<[f64; 2]>>,
    /// Features that belong to no body (noise) or were lost: drawn faded.
    pub faded: Vec<[f64; 2]>,
    /// Revolute joint positions.
    pub revolute: Vec<[f64; 2]>,
    /// Prismatic joints: a point on the axis and the unit axis.
    pub prismatic: Vec<([f64; 2], [f64; 2])>,
    /// Planned pushes: contact point, unit direction, length in pixels.
    pub pushes: Vec<([f64; 2], [f64; 2], f64)>,
    /// Trails: per body, per feature, positions over time.
    pub trails: Vec<Vec<Vec<[f64; 2]>>>,
}

fn blend(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3], alpha: f32) {
    if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (v, c) in p.0.iter_mut().zip(c) {
        *v = (*v as f32 * (1.0 - alpha) + c as f32 * alpha).round() as u8;
    }
}

/// A filled disc with a dark rim (readable on any background).
pub fn disc(img: &mut RgbImage, centre: [f64; 2], radius: f64, c: [u8; 3], alpha: f32) {
    let r_out = radius + 1.0;
    let (x0, x1) = (
        (centre[0] - r_out).floor() as i64,
        (centre[0] + r_out).ceil() as i64,
    );
    let (y0, y1) = (
        (centre[1] - r_out).floor() as i64,
        (centre[1] + r_out).ceil() as i64,
    );
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = ((x as f64 - centre[0]).powi(2) + (y as f64 - centre[1]).powi(2)).sqrt();
            if d <= radius {
                blend(img, x, y, c, alpha);
            } else if d <= r_out {
                blend(img, x, y, [0, 0, 0], alpha * 0.8);
            }
        }
    }
}

/// A line of the given width.
pub fn line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], width: f64, c: [u8; 3], alpha: f32) {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let steps = (len * 2.0).ceil().max(1.0) as usize;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
        let r = width / 2.0;
        for dy in -(r.ceil() as i64)..=(r.ceil() as i64) {
            for dx in -(r.ceil() as i64)..=(r.ceil() as i64) {
                if ((dx * dx + dy * dy) as f64) <= r * r + 0.25 {
                    blend(
                        img,
                        p[0].round() as i64 + dx,
                        p[1].round() as i64 + dy,
                        c,
                        alpha,
                    );
                }
            }
        }
    }
}

/// An arrow from `from` along `dir` for `len` pixels.
pub fn arrow(img: &mut RgbImage, from: [f64; 2], dir: [f64; 2], len: f64, c: [u8; 3]) {
    let len = len.max(20.0);
    let to = [from[0] + dir[0] * len, from[1] + dir[1] * len];
    line(img, from, to, 5.0, [0, 0, 0], 0.8);
    line(img, from, to, 3.0, c, 1.0);
    let head = 12.0;
    for s in [-1.0f64, 1.0] {
        let (sn, cs) = (s * 0.45f64).sin_cos();
        let back = [-dir[0], -dir[1]];
        let h = [cs * back[0] - sn * back[1], sn * back[0] + cs * back[1]];
        line(
            img,
            to,
            [to[0] + h[0] * head, to[1] + h[1] * head],
            3.0,
            c,
            1.0,
        );
    }
}

/// Draw an overlay on a copy of `frame`.
pub fn draw(frame: &RgbImage, overlay: &Overlay) -> RgbImage {
    let mut img = frame.clone();
    for (b, trails) in overlay.trails.iter().enumerate() {
        let c = BODY_COLOURS[b % BODY_COLOURS.len()];
        for t in trails {
            for w in t.windows(2) {
                line(&mut img, w[0], w[1], 1.0, c, 0.6);
            }
        }
    }
    for &p in &overlay.faded {
        disc(&mut img, p, 1.5, [255, 255, 255], 0.35);
    }
    for (b, pts) in overlay.bodies.iter().enumerate() {
        let c = BODY_COLOURS[b % BODY_COLOURS.len()];
        for &p in pts {
            disc(&mut img, p, 2.5, c, 1.0);
        }
    }
    let diag = ((img.width() as f64).powi(2) + (img.height() as f64).powi(2)).sqrt();
    for &(p, u) in &overlay.prismatic {
        let a = [p[0] - u[0] * diag, p[1] - u[1] * diag];
        let b = [p[0] + u[0] * diag, p[1] + u[1] * diag];
        line(&mut img, a, b, 5.0, [0, 0, 0], 0.6);
        line(&mut img, a, b, 3.0, JOINT_COLOUR, 1.0);
    }
    for &p in &overlay.revolute {
        disc(&mut img, p, 7.0, JOINT_COLOUR, 1.0);
    }
    for &(p, d, l) in &overlay.pushes {
        arrow(&mut img, p, d, l, PUSH_COLOUR);
    }
    img
}

/// The overlay of a learned scene at frame `frame`: bodies coloured (body 0, usually the
/// background, grey), noise features faded, joints mapped from frame 0 to `frame` with the first
/// of their bodies' motion.
pub fn overlay_from_joints(
    joints: &articulate_joints::JointSet,
    frame: usize,
    trails: bool,
) -> Overlay {
    let g = &joints.bodies.graph;
    let frame = frame.min(g.frames.saturating_sub(1) as usize);
    let pos = |v: u32, k: usize| {
        let p = g.features[v as usize].positions[k];
        [p[0] as f64, p[1] as f64]
    };
    let mut o = Overlay {
        faded: joints.bodies.noise.iter().map(|&v| pos(v, frame)).collect(),
        ..Overlay::default()
    };
    for b in &joints.bodies.bodies {
        // A partial body is drawn while it was observed; after that its features, lost, are
        // faded where they were last seen.
        let last_seen = (b.observed_frames as usize).saturating_sub(1).min(frame);
        let points = b.vertices.iter().map(|&v| pos(v, last_seen));
        if last_seen < frame {
            o.faded.extend(points);
            o.bodies.push(Vec::new());
        } else {
            o.bodies.push(points.collect());
        }
        if trails {
            o.trails.push(
                b.vertices
                    .iter()
                    .map(|&v| (0..=last_seen).map(|k| pos(v, k)).collect())
                    .collect(),
            );
        }
    }
    for j in &joints.joints {
        let body = &joints.bodies.bodies[j.bodies[0] as usize];
        let src: Vec<[f64; 2]> = body.vertices.iter().map(|&v| pos(v, 0)).collect();
        let dst: Vec<[f64; 2]> = body.vertices.iter().map(|&v| pos(v, frame)).collect();
        let t = articulate_plan::rigid_fit(&src, &dst).unwrap_or(articulate_plan::Rigid2 {
            theta: 0.0,
            t: [0.0, 0.0],
        });
        let p = t.apply(j.position);
        match j.axis {
            Some(u) => {
                let (s, c) = t.theta.sin_cos();
                o.prismatic
                    .push((p, [c * u[0] - s * u[1], s * u[0] + c * u[1]]));
            }
            None => o.revolute.push(p),
        }
    }
    o
}

/// Delay between two frames of [`GifWriter`]'s animation, milliseconds (10 frames per second).
pub const GIF_FRAME_DELAY_MS: u32 = 100;

/// NeuQuant sampling factor of the GIF colour quantiser (1 best, 30 fastest): 10.
pub const GIF_QUANTISER_SPEED: i32 = 10;

/// Frames wider than this are shrunk by a whole factor for [`GifWriter`] (a 640-px frame to 320):
/// 480. A GIF's 256 colours and LZW code the sensor noise of a full frame poorly (18 MB for the
/// demo's 60 frames at full size).
pub const GIF_MAX_WIDTH: u32 = 480;

/// A `Write` into a buffer the [`GifWriter`] keeps (the encoder writes the GIF's trailer when it
/// is dropped, and gives its writer back only then).
struct SharedBuffer(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);

impl std::io::Write for SharedBuffer {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// An animated GIF built frame by frame in memory (compressed), looping forever; frames wider
/// than [`GIF_MAX_WIDTH`] are shrunk.
pub struct GifWriter {
    encoder: image::codecs::gif::GifEncoder<SharedBuffer>,
    bytes: std::rc::Rc<std::cell::RefCell<Vec<u8>>>,
}

impl Default for GifWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl GifWriter {
    /// An empty animation.
    pub fn new() -> Self {
        let bytes = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(
            SharedBuffer(bytes.clone()),
            GIF_QUANTISER_SPEED,
        );
        // Only fails on a write error, which the buffer does not have.
        let _ = encoder.set_repeat(image::codecs::gif::Repeat::Infinite);
        GifWriter { encoder, bytes }
    }

    /// Append a frame.
    pub fn push(&mut self, frame: &RgbImage) -> Result<(), image::ImageError> {
        let factor = frame.width().div_ceil(GIF_MAX_WIDTH).max(1);
        let rgba = if factor > 1 {
            image::imageops::resize(
                &image::DynamicImage::ImageRgb8(frame.clone()).to_rgba8(),
                (frame.width() / factor).max(1),
                (frame.height() / factor).max(1),
                image::imageops::FilterType::Triangle,
            )
        } else {
            image::DynamicImage::ImageRgb8(frame.clone()).to_rgba8()
        };
        self.encoder.encode_frame(image::Frame::from_parts(
            rgba,
            0,
            0,
            image::Delay::from_numer_denom_ms(GIF_FRAME_DELAY_MS, 1),
        ))
    }

    /// The GIF file's bytes.
    pub fn finish(self) -> Vec<u8> {
        let GifWriter { encoder, bytes } = self;
        drop(encoder);
        bytes.take()
    }
}
