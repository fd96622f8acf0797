//! Several recordings of one scene (`articulate run REC1 REC2`): tracked as one sequence, so a
//! joint must explain every push. In the `two-pushes` family the first push slides both objects
//! without turning them, which one recording cannot tell from a prismatic joint with the table;
//! the second push turns them and removes that joint.

mod common;

use std::path::Path;

use common::{assert_ok, read_json, run, temp_dir};

/// Joints of a model file as (kind, position), in model order.
fn joints(model: &serde_json::Value) -> Vec<(String, [f64; 2])> {
    model["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| {
            let p = &j["position"];
            (
                j["kind"].as_str().expect("kind").to_string(),
                [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()],
            )
        })
        .collect()
}

fn learn(inputs: &[&Path], out: &Path) -> serde_json::Value {
    let mut args = vec!["run".to_string()];
    args.extend(inputs.iter().map(|p| p.to_str().unwrap().to_string()));
    args.extend(["-o".into(), out.to_str().unwrap().into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run("articulate", &args, None);
    assert_ok(&o, &format!("articulate {}", args.join(" ")));
    read_json(out)
}

#[test]
fn a_second_recording_removes_the_coincidental_joint_of_the_first() {
    let dir = temp_dir("recordings");
    let o = run(
        "articulate",
        &[
            "sim",
            "--object",
            "two-pushes",
            "--seed",
            "0",
            "--split-pushes",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&o, "articulate sim --split-pushes");
    let (first, second) = (dir.join("push_1"), dir.join("push_2"));
    let truth = articulate_sim::read_truth(&dir.join(articulate_sim::TRUTH_FILE)).unwrap();
    let true_pivots: Vec<[f64; 2]> = truth.joints.iter().map(|j| j.position).collect();
    assert_eq!(true_pivots.len(), 2);
    let near_a_true_pivot = |p: [f64; 2]| {
        true_pivots
            .iter()
            .any(|t| (t[0] - p[0]).hypot(t[1] - p[1]) < 3.0)
    };

    // The first push alone: both hinges, and a slide that is not there (an object against the
    // table).
    let alone = joints(&learn(&[&first], &dir.join("first.json")));
    let hinges = alone
        .iter()
        .filter(|j| j.0 == "revolute" && near_a_true_pivot(j.1))
        .count();
    assert_eq!(hinges, 2, "{alone:?}");
    assert!(alone.iter().any(|j| j.0 == "prismatic"), "{alone:?}");

    // Both recordings: exactly the two hinges.
    let both = joints(&learn(&[&first, &second], &dir.join("both.json")));
    assert_eq!(both.len(), 2, "{both:?}");
    assert!(
        both.iter()
            .all(|j| j.0 == "revolute" && near_a_true_pivot(j.1)),
        "{both:?}"
    );

    // Two recordings are one sequence: the frames in one folder give the same joints.
    let all = dir.join("all");
    std::fs::create_dir_all(&all).unwrap();
    let mut k = 0;
    for part in [&first, &second] {
        let mut files: Vec<_> = std::fs::read_dir(part)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for f in files {
            std::fs::copy(&f, all.join(articulate_sim::frame_file_name(k))).unwrap();
            k += 1;
        }
    }
    assert_eq!(k, truth.frame_count);
    assert_eq!(joints(&learn(&[&all], &dir.join("all.json"))), both);
}

#[test]
fn recordings_of_different_sizes_or_stdin_among_several_are_refused() {
    let dir = temp_dir("recordings-bad");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for (d, w) in [(&a, 64u32), (&b, 48)] {
        std::fs::create_dir_all(d).unwrap();
        for k in 0..3 {
            image::GrayImage::from_fn(w, 48, |x, y| {
                image::Luma([((x * 7 + y * 3 + k) % 251) as u8])
            })
            .save(d.join(format!("f{k}.png")))
            .unwrap();
        }
    }
    let out = dir.join("m.json");
    let o = run(
        "articulate",
        &[
            "run",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(b.to_str().unwrap()) && err.contains("48x48"),
        "{err}"
    );
    assert!(!out.exists());
    let o = run(
        "articulate-track",
        &[
            a.to_str().unwrap(),
            "-",
            "-o",
            dir.join("t").to_str().unwrap(),
        ],
        Some(b""),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("stdin"), "{err}");
}
