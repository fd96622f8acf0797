//! Workspace-level tests of articulate (see `tests/`): golden files of every stage's format in
//! `fixtures/golden/`, checked byte for byte, so a change to a format or to a stage's numbers is
//! seen, and a file written on one machine reads on another.
//!
//! The binary-level tests (pipe equals run, bad inputs, end to end per object) live beside the
//! binaries in `crates/articulate/tests/`, where cargo provides their paths.

pub mod fuzzing;

use articulate_traj::{FrameRecord, TrackHeader, TrackPoint, TrackSet, TrackSetBuilder};

/// A small hand-made scene, the same on every machine: a static background grid, a sliding link
/// turning about (60, 40) and a second link turning unevenly about its own pivot on the first, over
/// 12 frames, with deterministic sub-pixel jitter.
pub fn golden_tracks() -> TrackSet {
    let mut b = TrackSetBuilder::new(TrackHeader::new(160, 120, "golden"));
    let jitter = |i: u32, f: u32, c: u32| -> f32 {
        let mut x = (i as u64) << 32 ^ (f as u64) << 8 ^ c as u64;
        x = x.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        x ^= x >> 29;
        ((x % 1001) as f32 / 1000.0 - 0.5) * 0.1
    };
    let mut base: Vec<([f32; 2], u32)> = Vec::new();
    for gx in 0..6 {
        for gy in 0..4 {
            base.push(([8.0 + 28.0 * gx as f32, 6.0 + 30.0 * gy as f32], 0));
        }
    }
    for i in 0..4 {
        for j in 0..3 {
            base.push(([66.0 + 9.0 * i as f32, 34.0 + 7.0 * j as f32], 1));
            base.push(([97.0 + 7.0 * j as f32, 50.0 + 9.0 * i as f32], 2));
        }
    }
    for f in 0..12u32 {
        let a = 0.04 * f as f32; // link 1 turns about (60, 40)
                                 // Link 2 turns about its pivot (104, 42) on link 1, not in proportion to link 1 (in
                                 // proportion, link 2 would turn about a fixed point of the image: a coincidental joint
                                 // to the background that no observation could rule out).
        let c = -0.03 * f as f32 - 0.003 * (f * f) as f32;
        let rot = |p: [f32; 2], o: [f32; 2], t: f32| {
            let (s, co) = t.sin_cos();
            let (x, y) = (p[0] - o[0], p[1] - o[1]);
            [o[0] + co * x - s * y, o[1] + s * x + co * y]
        };
        let points = base
            .iter()
            .enumerate()
            .map(|(i, (p, l))| {
                // The object also slides, so no link turns about a point fixed in the image.
                let slide = [0.9 * f as f32, 0.4 * f as f32];
                let q = match l {
                    0 => *p,
                    1 => rot(*p, [60.0, 40.0], a),
                    _ => rot(rot(*p, [104.0, 42.0], c), [60.0, 40.0], a),
                };
                let q = if *l == 0 {
                    q
                } else {
                    [q[0] + slide[0], q[1] + slide[1]]
                };
                let i = i as u32;
                TrackPoint::tracked(i, q[0] + jitter(i, f, 0), q[1] + jitter(i, f, 1))
            })
            .collect();
        b.push(&FrameRecord { frame: f, points })
            .expect("consistent frames");
    }
    b.build()
}
