//! `articulate render --sequence DIR --gif PATH`: the whole interaction, one overlay per frame,
//! as a frame folder and an animated GIF.

mod common;

use common::*;
use image::AnimationDecoder;

#[test]
fn the_interaction_is_drawn_frame_by_frame_and_as_a_gif() {
    let frames = scissors_frames();
    let d = temp_dir("render-interaction");
    let (model, keep) = (d.join("model.json"), d.join("stages"));
    run_keep(frames, &model, &keep);
    let joints = keep.join("joints.bin");
    let (seq, gif) = (d.join("seq"), d.join("interaction.gif"));
    let out = run(
        "articulate",
        &[
            "render",
            frames.to_str().unwrap(),
            "--joints",
            joints.to_str().unwrap(),
            "--sequence",
            seq.to_str().unwrap(),
            "--gif",
            gif.to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&out, "articulate render --sequence --gif");
    let n = std::fs::read_dir(frames)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    // One PNG per frame, the frames' size, the learned joint drawn in the joint colour at its
    // frame-0 position on the first one.
    let mut pngs: Vec<_> = std::fs::read_dir(&seq)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    pngs.sort();
    assert_eq!(pngs.len(), n);
    assert!(pngs[0].ends_with("frame_0000.png"));
    let first = image::open(&pngs[0]).unwrap().to_rgb8();
    let source = image::open(frames.join("frame_0000.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(first.dimensions(), source.dimensions());
    let m = read_json(&model);
    let p = &m["joints"][0]["position"];
    let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
    let px = first.get_pixel(x.round() as u32, y.round() as u32).0;
    assert_eq!(px, articulate::render::JOINT_COLOUR, "pivot pixel {px:?}");
    assert_ne!(source.get_pixel(x.round() as u32, y.round() as u32).0, px);
    // Later frames carry trails: they differ from the plain frames at more pixels.
    let last = image::open(pngs.last().unwrap()).unwrap().to_rgb8();
    let plain = image::open(frames.join(format!("frame_{:04}.png", n - 1)))
        .unwrap()
        .to_rgb8();
    let changed = |a: &image::RgbImage, b: &image::RgbImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    };
    assert!(changed(&last, &plain) > changed(&first, &source));
    // The GIF: every frame, at half size (frames wider than render::GIF_MAX_WIDTH shrink).
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let gif_frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(gif_frames.len(), n);
    assert_eq!(
        gif_frames[0].buffer().dimensions(),
        (source.width() / 2, source.height() / 2)
    );
    // A frames source shorter than the learned scene is refused, naming it.
    let short = d.join("short");
    std::fs::create_dir_all(&short).unwrap();
    for k in 0..3 {
        let f = format!("frame_{k:04}.png");
        std::fs::copy(frames.join(&f), short.join(&f)).unwrap();
    }
    let out = run(
        "articulate",
        &[
            "render",
            short.to_str().unwrap(),
            "--joints",
            joints.to_str().unwrap(),
            "--gif",
            d.join("short.gif").to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("short") && err.contains("3 frames"), "{err}");
    assert!(!d.join("short.gif").exists());
}
