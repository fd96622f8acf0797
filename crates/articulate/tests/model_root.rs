//! `articulate-model --root BODY`: the named body roots its object; an unknown id is refused.

mod common;

use common::*;

#[test]
fn a_named_root_is_used_and_an_unknown_one_refused() {
    let joints = stage_files().join("joints.bin");
    let default = run("articulate-model", &[joints.to_str().unwrap()], None);
    assert!(default.status.success());
    let m: serde_json::Value = serde_json::from_slice(&default.stdout).unwrap();
    // An object with a joint, rooted at its other body.
    let joint = &m["joints"][0];
    let (object, parent, child) = (
        joint["object"].as_u64().unwrap() as usize,
        joint["parent"].as_u64().unwrap(),
        joint["child"].as_u64().unwrap(),
    );
    assert_eq!(m["objects"][object]["root"].as_u64(), Some(parent));
    let c = child.to_string();
    let named = run(
        "articulate-model",
        &[joints.to_str().unwrap(), "--root", &c],
        None,
    );
    assert_ok(&named, "articulate-model --root");
    let m: serde_json::Value = serde_json::from_slice(&named.stdout).unwrap();
    assert_eq!(m["objects"][object]["root"].as_u64(), Some(child));
    assert_eq!(m["joints"][0]["parent"].as_u64(), Some(child));
    let bad = run(
        "articulate-model",
        &[joints.to_str().unwrap(), "--root", "4000"],
        None,
    );
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("joints.bin") && err.contains("no such body"),
        "{err}"
    );
}

#[test]
fn run_takes_the_same_root() {
    let frames = scissors_frames();
    let d = temp_dir("run-root");
    let model = d.join("model.json");
    let (default_model, keep) = (d.join("default.json"), d.join("stages"));
    run_keep(frames, &default_model, &keep);
    let m = read_json(&default_model);
    let joint = &m["joints"][0];
    let (object, child) = (
        joint["object"].as_u64().unwrap() as usize,
        joint["child"].as_u64().unwrap(),
    );
    let c = child.to_string();
    let out = run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "-o",
            model.to_str().unwrap(),
            "--root",
            &c,
        ],
        None,
    );
    assert_ok(&out, "articulate run --root");
    let m = read_json(&model);
    assert_eq!(m["objects"][object]["root"].as_u64(), Some(child));
    // An unknown body: exit 1 naming the frames, and no model written.
    let bad = d.join("bad.json");
    let out = run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "-o",
            bad.to_str().unwrap(),
            "--root",
            "4000",
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no such body"), "{err}");
    assert!(!bad.exists());
}
