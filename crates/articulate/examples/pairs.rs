//! Developer aid: every pair's evidence from a joints file, as JSON on stdout.
//! `cargo run --release -p articulate --example pairs -- JOINTS_FILE [A B]`
//! With `ROT=1`: instead, each body's rotation from frame 0 (degrees, every 5th frame), as text;
//! `ROT=members` adds each member's id, frame-0 and last positions, and its worst and RMS
//! distance from the body's fitted motion (px).

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: pairs JOINTS_FILE [A B]");
    let file = std::fs::File::open(path).expect("open");
    let set: articulate_joints::JointSet =
        articulate_format::decode(&mut std::io::BufReader::new(file), path).expect("decode");
    let want: Option<[u32; 2]> = match (args.get(2), args.get(3)) {
        (Some(a), Some(b)) => {
            let mut w: [u32; 2] = [a.parse().expect("A"), b.parse().expect("B")];
            w.sort();
            Some(w)
        }
        _ => None,
    };
    if std::env::var("ROT").is_ok() {
        // Each body's rotation from frame 0 (degrees), every 5th frame.
        let g = &set.bodies.graph;
        for (k, b) in set.bodies.bodies.iter().enumerate() {
            let m = articulate_graph::rigid_motion(&g.features, &b.vertices);
            let rot: Vec<String> = m
                .iter()
                .step_by(5)
                .map(|t| format!("{:.2}", t[1].atan2(t[0]).to_degrees()))
                .collect();
            println!(
                "body {k} ({} features): {}",
                b.vertices.len(),
                rot.join(" ")
            );
            if std::env::var("ROT").is_ok_and(|v| v == "members") {
                for &v in &b.vertices {
                    let f = &g.features[v as usize];
                    let (p0, pe) = (f.positions[0], f.positions[f.positions.len() - 1]);
                    let (mut worst, mut sum) = (0.0f64, 0.0f64);
                    for (t, q) in m.iter().zip(&f.positions) {
                        let x = t[0] * p0[0] as f64 - t[1] * p0[1] as f64 + t[2];
                        let y = t[1] * p0[0] as f64 + t[0] * p0[1] as f64 + t[3];
                        let d2 = (x - q[0] as f64).powi(2) + (y - q[1] as f64).powi(2);
                        worst = worst.max(d2);
                        sum += d2;
                    }
                    let rms = (sum / m.len() as f64).sqrt();
                    println!(
                        "  member {} {} {} {} {} {:.3} {:.3}",
                        f.id,
                        p0[0],
                        p0[1],
                        pe[0],
                        pe[1],
                        worst.sqrt(),
                        rms
                    );
                }
            }
        }
        return;
    }
    for p in &set.pairs {
        let mut ids = p.bodies;
        ids.sort();
        if want.is_none_or(|w| w == ids) {
            println!("{}", serde_json::to_string_pretty(p).expect("json"));
        }
    }
}
