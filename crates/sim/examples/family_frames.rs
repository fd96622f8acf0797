//! Writes frames 0, the middle one and the last of every scene family (issue 5) as PNGs, and a
//! contact sheet of the first and last frames of all of them.
//!
//! `cargo run --release -p articulate-sim --example family_frames -- [OUT_DIR] [SEED]`

use std::path::PathBuf;

use articulate_sim::{encode_png, family_spec, simulate, FAMILIES};
use image::{imageops, RgbImage};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "/tmp/articulate-family-frames".into()),
    );
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    std::fs::create_dir_all(&out)?;
    // Two columns (first, last frame) of half-size images, one row per family.
    let (tw, th) = (320u32, 240u32);
    let mut sheet = RgbImage::new(2 * tw, th * FAMILIES.len() as u32);
    for (row, name) in FAMILIES.iter().enumerate() {
        let spec = family_spec(name).ok_or("unknown family")?;
        let rec = simulate(&spec, seed)?;
        let n = rec.frames.len();
        for k in [0, n / 2, n - 1] {
            let p = out.join(format!("{name}_{k:02}.png"));
            std::fs::write(&p, encode_png(&rec.frames[k], &p)?)?;
        }
        for (col, k) in [0, n - 1].into_iter().enumerate() {
            let small = imageops::resize(&rec.frames[k], tw, th, imageops::FilterType::Triangle);
            imageops::replace(
                &mut sheet,
                &small,
                col as i64 * tw as i64,
                row as i64 * th as i64,
            );
        }
        println!(
            "{name}: {n} frames, {} links, {} joints",
            rec.truth.links.len(),
            rec.truth.joints.len()
        );
    }
    let p = out.join("families.png");
    std::fs::write(&p, encode_png(&sheet, &p)?)?;
    println!("{}", p.display());
    Ok(())
}
