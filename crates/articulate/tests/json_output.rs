//! `--json` on `articulate run`, `demo`, `plan` (an angle and a slide) and `eval`: one JSON object on stdout instead of
//! the human summary, whose figures are those of the model file, the simulator's ground truth and
//! the trials file.

mod common;

use std::path::Path;

use common::read_json;
use serde_json::Value;

fn json_of(args: &[&str]) -> Value {
    let o = common::run("articulate", args, None);
    common::assert_ok(&o, &format!("articulate {args:?}"));
    let text = String::from_utf8(o.stdout).expect("utf-8");
    assert_eq!(text.trim_end().lines().count(), 1, "one line: {text}");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

/// Run `articulate args`, which must fail on its input (exit 1); its stderr.
fn input_error(args: &[&str]) -> String {
    let o = common::run("articulate", args, None);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "articulate {args:?}: {err}");
    err
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn run_json_matches_the_model_file() {
    let frames = common::scissors_frames();
    let dir = common::temp_dir("json-run");
    let model = dir.join("model.json");
    let urdf = dir.join("model.urdf");
    let keep = dir.join("keep");
    let v = json_of(&[
        "run",
        frames.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--urdf",
        urdf.to_str().unwrap(),
        "--keep",
        keep.to_str().unwrap(),
        "--json",
    ]);
    let m = read_json(&model);
    assert_eq!(v["joints"], m["joints"]);
    assert_eq!(v["frames"], m["frames"]);
    assert_eq!(v["image"], m["image"]);
    assert_eq!(v["insufficient_evidence"], m["insufficient_evidence"]);
    let bodies = v["bodies"].as_array().unwrap();
    assert_eq!(bodies.len(), m["bodies"].as_array().unwrap().len());
    for (b, mb) in bodies.iter().zip(m["bodies"].as_array().unwrap()) {
        for k in ["id", "object", "features", "centroid", "background"] {
            assert_eq!(b[k], mb[k], "body field {k}");
        }
    }
    assert!(v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .any(|j| j["kind"] == "revolute" && f(&j["confidence"]) > 0.5));
    assert_eq!(v["outputs"]["model"], model.to_str().unwrap());
    assert_eq!(v["outputs"]["urdf"], urdf.to_str().unwrap());
    assert_eq!(v["outputs"]["keep"], keep.to_str().unwrap());
    assert_eq!(v["outputs"]["dot"], Value::Null);
    let t = &v["times"];
    let sum: f64 = ["track_s", "graph_s", "cluster_s", "joints_s", "model_s"]
        .iter()
        .map(|k| f(&t[*k]))
        .sum();
    assert!((sum - f(&t["total_s"])).abs() < 1e-9 && sum > 0.0, "{t}");
    let feats = &v["features"];
    assert!(f(&feats["detected"]) >= f(&feats["tracked_through_all_frames"]));
    assert_eq!(
        f(&feats["tracked_through_all_frames"]),
        f(&feats["in_bodies"]) + f(&feats["noise"])
    );
    // The human summary is the default, on stderr; --json without a model file is a usage error.
    let o = common::run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "-o",
            model.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.stdout.is_empty() && String::from_utf8_lossy(&o.stderr).contains("joint 0:"));
    let o = common::run(
        "articulate",
        &["run", frames.to_str().unwrap(), "--json"],
        None,
    );
    assert_eq!(o.status.code(), Some(2));

    // plan --json on the kept joints: the joint is one of the model's revolute joints.
    let p = json_of(&[
        "plan",
        "--joints",
        keep.join("joints.bin").to_str().unwrap(),
        "--angle",
        "90",
        "--json",
    ]);
    let id = &p["joint"]["id"];
    assert!(m["joints"]
        .as_array()
        .unwrap()
        .iter()
        .any(|j| &j["id"] == id && j["kind"] == "revolute"));
    assert!((f(&p["target_deg"]) - 90.0).abs() < 1e-9);
    assert!((f(&p["current_deg"]) + f(&p["remaining_deg"]) - 90.0).abs() < 1e-6);
    let push = &p["push"];
    assert!(f(&push["length_px"]) > 0.0);
    let dir_len = f(&push["direction"][0]).hypot(f(&push["direction"][1]));
    assert!((dir_len - 1.0).abs() < 1e-6);
    // Without --json, plan prints text.
    let o = common::run(
        "articulate",
        &[
            "plan",
            "--joints",
            keep.join("joints.bin").to_str().unwrap(),
            "--angle",
            "90",
        ],
        None,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.starts_with("joint ") && text.contains("push body"),
        "{text}"
    );
    // The scissors have no prismatic joint: a slide target is an error naming the file.
    let joints_file = keep.join("joints.bin");
    let err = input_error(&[
        "plan",
        "--joints",
        joints_file.to_str().unwrap(),
        "--slide",
        "5",
    ]);
    assert!(
        err.contains("joints.bin") && err.contains("prismatic"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_json_for_a_slide_and_for_every_joint_of_the_toy() {
    let dir = common::temp_dir("json-plan-slide");
    let frames = dir.join("frames");
    let keep = dir.join("keep");
    let o = common::run(
        "articulate",
        &[
            "sim",
            "--object",
            "toy",
            "--seed",
            "1",
            "--out",
            frames.to_str().unwrap(),
        ],
        None,
    );
    common::assert_ok(&o, "articulate sim");
    let model = dir.join("model.json");
    let o = common::run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "-o",
            model.to_str().unwrap(),
            "--keep",
            keep.to_str().unwrap(),
        ],
        None,
    );
    common::assert_ok(&o, "articulate run");
    let m = read_json(&model);
    let p = json_of(&[
        "plan",
        "--joints",
        keep.join("joints.bin").to_str().unwrap(),
        "--slide",
        "10",
        "--json",
    ]);
    let j = &m["joints"][p["joint"]["id"].as_u64().unwrap() as usize];
    assert_eq!(j["kind"], "prismatic");
    assert_eq!(
        (&p["joint"]["parent"], &p["joint"]["child"]),
        (&j["parent"], &j["child"])
    );
    // The slide now is where the exploration left it: an end of the observed range.
    let current = f(&p["current_px"]);
    let near_end = (current - f(&j["lower"]))
        .abs()
        .min((current - f(&j["upper"])).abs());
    assert!(
        near_end < 1.0,
        "slide {current} px, range {} .. {}",
        j["lower"],
        j["upper"]
    );
    assert!((f(&p["target_px"]) - 10.0).abs() < 1e-12);
    assert!((f(&p["remaining_px"]) - (10.0 - current)).abs() < 1e-9);
    // The push runs along the axis (turned by at most the base's turn in the exploration).
    let push = &p["push"];
    let along =
        f(&push["direction"][0]) * f(&j["axis"][0]) + f(&push["direction"][1]) * f(&j["axis"][1]);
    assert!(
        along.abs() > 0.95,
        "push direction {} against axis {}",
        push["direction"],
        j["axis"]
    );
    let longest = articulate_plan::PlanParams::default().max_step_px;
    assert!((f(&push["length_px"]) - (10.0 - current).abs().min(longest)).abs() < 1e-9);

    // A target for every joint of the toy (a chain with a branch): one plan each, in the order
    // to execute them, the joint nearest the object's root first.
    let targets: Vec<String> = m["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| {
            let v = if j["kind"] == "prismatic" { 10.0 } else { 60.0 };
            format!("{}={v}", j["id"])
        })
        .collect();
    let joints_file = keep.join("joints.bin");
    let mut args = vec!["plan", "--joints", joints_file.to_str().unwrap(), "--json"];
    for t in &targets {
        args.extend(["--target", t.as_str()]);
    }
    let p = json_of(&args);
    let plans = p["plans"].as_array().unwrap();
    assert_eq!(plans.len(), targets.len());
    let depths: Vec<f64> = plans.iter().map(|q| f(&q["depth"])).collect();
    assert!(depths.windows(2).all(|w| w[0] <= w[1]), "{depths:?}");
    assert_eq!(depths[0], 0.0);
    for q in plans {
        let j = &m["joints"][q["joint"].as_u64().unwrap() as usize];
        assert_eq!(q["kind"], j["kind"]);
        assert_eq!((&q["parent"], &q["child"]), (&j["parent"], &j["child"]));
        let (unit, target) = if j["kind"] == "prismatic" {
            ("px", 10.0)
        } else {
            ("deg", 60.0)
        };
        assert_eq!(q["unit"], unit);
        assert!((f(&q["target"]) - target).abs() < 1e-12);
        assert!((f(&q["current"]) + f(&q["remaining"]) - target).abs() < 1e-6);
        let d = &q["push"]["direction"];
        assert!((f(&d[0]).hypot(f(&d[1])) - 1.0).abs() < 1e-6);
    }
    // A joint the model does not have is an error naming the file.
    let err = input_error(&[
        "plan",
        "--joints",
        joints_file.to_str().unwrap(),
        "--target",
        "99=1",
    ]);
    assert!(err.contains("joints.bin") && err.contains("99"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn demo_json_matches_the_ground_truth() {
    let dir = common::temp_dir("json-demo");
    let out = dir.join("demo");
    let v = json_of(&["demo", "--out", out.to_str().unwrap(), "--json"]);
    assert_eq!(v["object"], "scissors");
    assert_eq!(v["seed"], 1);
    let truth = read_json(&out.join("frames").join(articulate_sim::TRUTH_FILE));
    assert_eq!(v["frames"], truth["frame_count"]);
    let pivot = &truth["joints"][0]["position"];
    let (px, py) = (f(&pivot[0]), f(&pivot[1]));
    let joints = v["joints"].as_array().unwrap();
    let j = joints
        .iter()
        .find(|j| j["kind"] == "revolute")
        .unwrap_or_else(|| panic!("no revolute joint: {v}"));
    let err = (f(&j["position"][0]) - px).hypot(f(&j["position"][1]) - py);
    assert!(err < 3.0, "pivot {err:.2} px from the truth");
    // The model written is the one summarised.
    assert_eq!(v["joints"], read_json(&out.join("model.json"))["joints"]);
    // The task's figures; the files it lists exist.
    assert_eq!(v["task"]["unit"], "deg");
    assert_eq!(v["task"]["joint_kind"], "revolute");
    assert!((f(&v["task"]["target"]) - 90.0).abs() < 1e-9);
    assert!(v["task"]["pushes"].is_array());
    for (k, p) in v["outputs"].as_object().unwrap() {
        let p = Path::new(p.as_str().unwrap());
        assert!(p.exists(), "outputs.{k}: {} missing", p.display());
    }
    assert!(f(&v["total_s"]) >= f(&v["times"]["simulate_s"]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn eval_json_has_the_tables_figures() {
    let dir = common::temp_dir("json-eval");
    let trials_file = dir.join("trials.json");
    let v = json_of(&[
        "eval",
        "--objects",
        "scissors,stapler",
        "--seeds",
        "1",
        "--trials",
        trials_file.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["trials"], 2);
    assert_eq!(v["task"], Value::Null);
    let trials = read_json(&trials_file);
    let rows = v["objects"].as_array().unwrap();
    assert_eq!(
        rows.iter().map(|r| r["object"].clone()).collect::<Vec<_>>(),
        ["scissors", "stapler"]
    );
    for r in rows {
        let of: Vec<&Value> = trials
            .as_array()
            .unwrap()
            .iter()
            .filter(|t| t["object"] == r["object"])
            .collect();
        assert_eq!(r["trials"], of.len());
        let ok = of
            .iter()
            .filter(|t| t["score"]["structure_correct"] == true)
            .count();
        assert_eq!(r["structure_correct"], ok);
        assert!(
            (f(&r["structure_correct_pct"]) - 100.0 * ok as f64 / of.len() as f64).abs() < 1e-9
        );
        let errs: Vec<f64> = of
            .iter()
            .flat_map(|t| {
                t["score"]["revolute_errors_px"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default()
            })
            .map(|e| f(&e))
            .collect();
        if errs.is_empty() {
            assert_eq!(r["revolute_error_px"], Value::Null);
        } else {
            let m = f(&r["revolute_error_px"]["median"]);
            assert!(
                errs.iter().any(|e| (e - m).abs() < 1e-12),
                "{m} not among {errs:?}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
