//! Detection, pyramid and tracking of 500 points on two 640x480 frames of a simulated push, ours
//! and, with `--features peers`, the pure-Rust peers on the same frames and the same points:
//! `cargo bench -p articulate-benches --bench tracking --features peers`.
//!
//! Every measurement runs on one thread (a one-thread rayon pool; the peers that use rayon run in
//! it too), except `ours/default/rayon`, on rayon's default pool. Tracking is one frame's work in
//! a sequence: the pyramid of the new frame and tracking the points into it (the previous frame's
//! pyramid is kept; ours steps back and forth over the pair, its buffers grown), except kornia's,
//! which builds both pyramids and its gradients each call (its API takes images). `opencv-work`
//! is our tracker without the forward-backward check and the rigid refinement, the work the
//! peers' plain calls and OpenCV's do; `optical-flow-lk/fb` is that crate's forward-backward
//! variant.

use articulate_track::{BenchPyramid, GrayImage, Tracker, TrackerParams};
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};

/// The frame pair tracked (the push is under way: the blade turns).
const PAIR: (usize, usize) = (30, 31);

fn one_thread<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool")
        .install(f)
}

struct Inputs {
    a: GrayImage,
    b: GrayImage,
    points: Vec<[f32; 2]>,
}

fn inputs() -> Inputs {
    let frames = articulate_benches::scissors_frames(PAIR.1 + 1);
    let a = frames[PAIR.0].clone();
    let b = frames[PAIR.1].clone();
    let points = articulate_track::detect_features(&a, &TrackerParams::default()).expect("detects");
    assert!(points.len() >= 400, "{} points", points.len());
    Inputs { a, b, points }
}

/// OpenCV's work: no forward-backward check, no rigid refinement.
fn opencv_work() -> TrackerParams {
    TrackerParams {
        fb_threshold: None,
        rotation_refinement: false,
        ..TrackerParams::default()
    }
}

fn ours(c: &mut Criterion, inp: &Inputs) {
    let mut g = c.benchmark_group("detect");
    g.sample_size(20);
    let params = TrackerParams::default();
    g.bench_function("ours", |b| {
        one_thread(|| b.iter(|| articulate_track::detect_features(&inp.a, &params).expect("ok")))
    });
    g.finish();

    let mut g = c.benchmark_group("pyramid");
    g.sample_size(30);
    g.bench_function("ours", |b| {
        let mut p = BenchPyramid::default();
        one_thread(|| b.iter(|| p.build(&inp.b, &params)))
    });
    g.finish();

    let mut g = c.benchmark_group("track_500");
    g.sample_size(20);
    for (name, params, single) in [
        ("ours/default", TrackerParams::default(), true),
        ("ours/opencv-work", opencv_work(), true),
        ("ours/default/rayon", TrackerParams::default(), false),
    ] {
        // Steady state, as in a sequence: the tracker's buffers have grown (two steps before
        // timing), then each step tracks the points to the other frame of the pair.
        let run = |iters: u64| {
            let mut t = Tracker::with_points(params.clone(), &inp.a, &inp.points).expect("ok");
            t.step(&inp.b).expect("steps");
            t.step(&inp.a).expect("steps");
            let start = Instant::now();
            for i in 0..iters {
                t.step(if i % 2 == 0 { &inp.b } else { &inp.a })
                    .expect("steps");
            }
            start.elapsed()
        };
        g.bench_function(name, |b| {
            if single {
                one_thread(|| b.iter_custom(run))
            } else {
                b.iter_custom(run)
            }
        });
    }
    g.finish();
}

#[cfg(feature = "peers")]
mod peers {
    use super::*;
    use optical_flow_lk::{TrackParams, DEFAULT_FB_THRESHOLD, DEFAULT_MIN_EIGEN_THRESHOLD};

    fn luma8(img: &GrayImage) -> image::GrayImage {
        img.to_luma8()
    }

    fn kornia(img: &GrayImage) -> kornia_image::Image<f32, 1> {
        let size = kornia_image::ImageSize {
            width: img.width() as usize,
            height: img.height() as usize,
        };
        // The peers read 8-bit frames: the same values for kornia, as f32.
        let data = luma8(img).into_raw().into_iter().map(f32::from).collect();
        kornia_image::Image::new(size, data).expect("image")
    }

    pub fn run(c: &mut Criterion, inp: &Inputs) {
        let (a8, b8) = (luma8(&inp.a), luma8(&inp.b));
        let pts: Vec<(f32, f32)> = inp.points.iter().map(|p| (p[0], p[1])).collect();
        let lk = TrackParams {
            window_size: 21,
            max_iterations: 30,
            min_eigen_threshold: DEFAULT_MIN_EIGEN_THRESHOLD,
        };

        let mut g = c.benchmark_group("detect");
        g.sample_size(20);
        g.bench_function("optical-flow-lk", |b| {
            one_thread(|| b.iter(|| optical_flow_lk::good_features_to_track(&a8, 0.01, 7)))
        });
        g.finish();

        let mut g = c.benchmark_group("pyramid");
        g.sample_size(30);
        g.bench_function("optical-flow-lk", |b| {
            let mut p = Vec::new();
            one_thread(|| b.iter(|| optical_flow_lk::build_pyramid_into(&b8, 4, &mut p)))
        });
        let bk = kornia(&inp.b);
        g.bench_function("kornia-imgproc", |b| {
            one_thread(|| b.iter(|| kornia_imgproc::pyramid::build_pyramid(&bk, 3).expect("ok")))
        });
        g.finish();

        let mut g = c.benchmark_group("track_500");
        g.sample_size(20);
        let pa = optical_flow_lk::build_pyramid(&a8, 4);
        let mut pb = Vec::new();
        g.bench_function("optical-flow-lk", |b| {
            one_thread(|| {
                b.iter(|| {
                    optical_flow_lk::build_pyramid_into(&b8, 4, &mut pb);
                    optical_flow_lk::calc_optical_flow_ex(&pa, &pb, &pts, None, lk)
                })
            })
        });
        g.bench_function("optical-flow-lk/fb", |b| {
            one_thread(|| {
                b.iter(|| {
                    optical_flow_lk::build_pyramid_into(&b8, 4, &mut pb);
                    optical_flow_lk::calc_optical_flow_fb(
                        &pa,
                        &pb,
                        &pts,
                        None,
                        lk,
                        DEFAULT_FB_THRESHOLD,
                    )
                })
            })
        });
        let (ka, kb) = (kornia(&inp.a), kornia(&inp.b));
        let params = kornia_imgproc::optical_flow_pyr_lk::PyrLKParams::default();
        g.bench_function("kornia-imgproc", |b| {
            one_thread(|| {
                b.iter(|| {
                    kornia_imgproc::optical_flow_pyr_lk::calc_optical_flow_pyr_lk(
                        &ka,
                        &kb,
                        &inp.points,
                        None,
                        &params,
                    )
                    .expect("tracks")
                })
            })
        });
        g.finish();
    }
}

fn tracking(c: &mut Criterion) {
    let inp = inputs();
    ours(c, &inp);
    #[cfg(feature = "peers")]
    peers::run(c, &inp);
}

criterion_group!(benches, tracking);
criterion_main!(benches);
