//! Joint-type decisions on the Sturm et al. articulation logs (see `articulate::sturm`).
//! `cargo run --release -p articulate --example sturm -- [DIR]` (default
//! `../shared/data/external/sturm_articulation_logs`). `FILES=1` also lists every log;
//! `NOISE=jitter` sets σ from the sample-to-sample jitter instead of the best fit (comparison).

use articulate::sturm;
use articulate_joints::MotionParams;

fn main() {
    let root = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/data/external/sturm_articulation_logs".into());
    let root = std::path::Path::new(&root);
    let rule = match std::env::var("NOISE").as_deref() {
        Ok("jitter") => sturm::NoiseRule::Jitter,
        _ => sturm::NoiseRule::BestFit,
    };
    let results = match sturm::evaluate_all(root, &MotionParams::default(), rule) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    if std::env::var_os("FILES").is_some() {
        println!(
            "| file | label | test | decision | confidence | BIC margin | radius (m) | centre (m) | axis | noise (mm) | line rms (mm) | circle rms (mm) | off-plane (mm) | yaw range (°) | yaw scale (m) | positions only |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &results {
            let f = &r.fit;
            println!(
                "| {} | {} | {} | {} | {:.3} | {:.1} | {:.3} | ({:.3}, {:.3}) | ({:.3}, {:.3}) | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} |{}",
                r.file.trim_start_matches(&format!("{}/", root.display())),
                r.label.name(),
                if r.path_fit.is_some() { "poses" } else { "path" },
                f.relation.name(),
                f.confidence,
                f.bic_margin,
                f.revolute.radius,
                f.revolute.centre[0],
                f.revolute.centre[1],
                f.prismatic.axis[0],
                f.prismatic.axis[1],
                1e3 * f.noise,
                1e3 * f.prismatic.rms,
                1e3 * f.revolute.rms,
                1e3 * r.off_plane,
                f.yaw_range_rad
                    .map_or("–".into(), |y| format!("{:.1}", y.to_degrees())),
                f.yaw_scale.map_or("–".into(), |l| format!("{l:.3}")),
                r.path_fit.as_ref().map_or("–", |p| p.relation.name()),
                if f.note.is_empty() {
                    String::new()
                } else {
                    format!(" {}", f.note)
                }
            );
        }
        println!();
    }
    print!("{}", sturm::table(&sturm::summarize(&results), &results));
}
