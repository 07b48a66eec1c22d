//! A user's files are sacred: every command that writes refuses a folder liquidsim did not write
//! and leaves it exactly as it was; paths that name no folder of their own are refused; an
//! output liquidsim wrote is replaced whole; `--backend auto` says what it chose in one notice.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn liquidsim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_liquidsim"));
    c.env("WGPU_BACKEND", "vulkan");
    c
}

fn run(args: &[&std::ffi::OsStr], cwd: &Path) -> Output {
    liquidsim().args(args).current_dir(cwd).output().unwrap()
}

/// Every file under `dir`: relative path → bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A user's folder: a file, a hidden file and a sub-folder with a file.
fn user_folder(at: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    std::fs::create_dir_all(at.join("sub")).unwrap();
    std::fs::write(at.join("thesis.tex"), "chapter 1").unwrap();
    std::fs::write(at.join(".config"), "x = 1").unwrap();
    std::fs::write(at.join("sub/data.csv"), "1,2,3").unwrap();
    tree(at)
}

fn failed_with(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn os(s: &str) -> &std::ffi::OsStr {
    s.as_ref()
}

/// The argument lists of every command that writes, with `OUT` standing for the output path.
fn writing_commands(root: &Path) -> Vec<Vec<String>> {
    let scene = root.join("scenes/mug_water.toml").display().to_string();
    let slosh = root
        .join("scenes/slosh_mug_milk.toml")
        .display()
        .to_string();
    let sweep = root.join("scenes/sweeps/quick.toml").display().to_string();
    let small = ["--width", "32", "--height", "24", "--spp", "1"];
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let mut render = s(&[
        "render",
        &scene,
        "--out",
        "OUT",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    render.extend(s(&small));
    vec![
        render,
        s(&[
            "sequence",
            &slosh,
            "--out",
            "OUT",
            "--frames",
            "2",
            "--quiet",
            "--backend",
            "cpu",
        ]),
        s(&[
            "dataset",
            &sweep,
            "--out",
            "OUT",
            "--limit",
            "1",
            "--quiet",
            "--backend",
            "cpu",
        ]),
        s(&["eval", "fill", "no-such-dataset", "--out", "OUT", "--quiet"]),
        s(&[
            "eval",
            "viscosity",
            "no-such-dataset",
            "--out",
            "OUT",
            "--quiet",
        ]),
        s(&["assets", "--out", "OUT"]),
    ]
}

fn with_out(args: &[String], out: &Path) -> Vec<std::ffi::OsString> {
    args.iter()
        .map(|a| {
            if a == "OUT" {
                out.as_os_str().to_owned()
            } else {
                a.into()
            }
        })
        .collect()
}

#[test]
fn no_command_touches_a_folder_liquidsim_did_not_write() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::root();
    for args in writing_commands(&root) {
        let user = tmp.path().join(format!("user-{}", args[0]));
        let before = user_folder(&user);
        let argv = with_out(&args, &user);
        let o = liquidsim().args(&argv).output().unwrap();
        failed_with(&o, "not a liquidsim");
        assert_eq!(
            tree(&user),
            before,
            "{}: the user's folder changed",
            args[0]
        );
        // Nothing was left beside it either (no temporary folder).
        let beside: Vec<_> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(beside.is_empty(), "{}: left {beside:?}", args[0]);
    }
}

#[test]
fn a_foreign_file_inside_liquidsims_own_output_survives() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::root();
    // render and sequence: their earlier output with a user's note added is refused whole.
    for args in &writing_commands(&root)[..2] {
        let out = tmp.path().join(&args[0]);
        let argv = with_out(args, &out);
        let o = liquidsim().args(&argv).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::write(out.join("my-notes.txt"), "do not delete").unwrap();
        let before = tree(&out);
        let o = liquidsim().args(&argv).output().unwrap();
        failed_with(&o, "my-notes.txt");
        assert_eq!(tree(&out), before, "{}: its output changed", args[0]);
    }
    // A dataset keeps its folder and writes only its own files into it.
    let out = tmp.path().join("dataset");
    let argv = with_out(&writing_commands(&root)[2], &out);
    let o = liquidsim().args(&argv).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(out.join("my-notes.txt"), "do not delete").unwrap();
    let argv: Vec<_> = argv
        .into_iter()
        .map(|a| if a == "1" { "2".into() } else { a })
        .collect();
    let o = liquidsim().args(&argv).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("my-notes.txt")).unwrap(),
        "do not delete"
    );
    // preview: a user's PNG of the same name is not overwritten; a bad name leaves no file.
    let sample = tmp.path().join("render");
    std::fs::remove_file(sample.join("my-notes.txt")).unwrap();
    let theirs = tmp.path().join("holiday.png");
    std::fs::write(&theirs, b"\x89PNG not really").unwrap();
    let o = run(
        &[
            os("preview"),
            sample.as_os_str(),
            os("--out"),
            theirs.as_os_str(),
        ],
        tmp.path(),
    );
    failed_with(&o, "not a liquidsim contact sheet");
    assert_eq!(std::fs::read(&theirs).unwrap(), b"\x89PNG not really");
    let jpg = tmp.path().join("x.jpg");
    let o = run(
        &[
            os("preview"),
            sample.as_os_str(),
            os("--out"),
            jpg.as_os_str(),
        ],
        tmp.path(),
    );
    failed_with(&o, ".png");
    assert!(!jpg.exists(), "an empty x.jpg was left");
    // Its own contact sheet is replaced, and inside a sample it joins the sample's files, so
    // the next render into the sample still replaces it.
    for _ in 0..2 {
        let o = run(&[os("preview"), sample.as_os_str()], tmp.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(sample.join("preview.png").is_file());
    let argv = with_out(&writing_commands(&root)[0], &sample);
    let o = liquidsim().args(&argv).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn paths_that_hold_the_users_world_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let home = tmp.path().join("home");
    let work = home.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let root = common::root();
    let render = &writing_commands(&root)[0];
    let cases: Vec<(PathBuf, &str)> = vec![
        (PathBuf::from("."), "names no folder of its own"),
        (PathBuf::from(".."), "names no folder of its own"),
        (PathBuf::from("/"), "names no folder of its own"),
        (home.clone(), "home folder"),
        (work.clone(), "current folder"),
    ];
    for (out, why) in cases {
        let argv = with_out(render, &out);
        let o = liquidsim()
            .args(&argv)
            .current_dir(&work)
            .env("HOME", &home)
            .output()
            .unwrap();
        failed_with(&o, why);
    }
    assert_eq!(std::fs::read_dir(&home).unwrap().count(), 1, "home changed");
    assert_eq!(std::fs::read_dir(&work).unwrap().count(), 0, "work changed");
    // The same for a dataset (`.` in a folder that is not empty).
    std::fs::write(work.join("paper.pdf"), "x").unwrap();
    let argv = with_out(&writing_commands(&root)[2], Path::new("."));
    let o = liquidsim().args(&argv).current_dir(&work).output().unwrap();
    failed_with(&o, "names no folder of its own");
    assert_eq!(std::fs::read_dir(&work).unwrap().count(), 1);
}

#[test]
fn a_second_render_replaces_its_own_output_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::root();
    let out = tmp.path().join("sample");
    let sensor = root.join("scenes/kinect_mug_water.toml");
    let render = |scene: &Path| {
        let o = liquidsim()
            .arg("render")
            .arg(scene)
            .arg("--out")
            .arg(&out)
            .args(["--width", "32", "--height", "24", "--spp", "1"])
            .args(["--quiet", "--backend", "cpu"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(o.stdout.is_empty(), "--quiet printed {:?}", o.stdout);
    };
    render(&sensor);
    assert!(out.join("ir.png").is_file());
    // The second render has no sensor: the sensor files of the first must not linger.
    render(&root.join("scenes/mug_water.toml"));
    let names: Vec<String> = tree(&out).keys().map(|p| p.display().to_string()).collect();
    assert_eq!(
        names,
        [
            ".liquidsim-output.json",
            "depth_gt.exr",
            "labels.png",
            "meta.json",
            "rgb.png"
        ]
    );
    let marker: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join(".liquidsim-output.json")).unwrap())
            .unwrap();
    assert_eq!(marker["kind"], "sample");
    assert_eq!(marker["format_version"], 1);
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "leftovers"
    );
}

#[test]
fn auto_backend_says_what_it_chose_in_one_notice_and_no_error() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::root();
    let o = Command::new(env!("CARGO_BIN_EXE_liquidsim"))
        .arg("render")
        .arg(root.join("scenes/mug_water.toml"))
        .arg("--out")
        .arg(tmp.path().join("s"))
        .args(["--width", "16", "--height", "12", "--spp", "1", "--quiet"])
        .env_remove("WGPU_BACKEND")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let notices: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(notices.len(), 1, "{err}");
    assert!(notices[0].starts_with("liquidsim: "), "{err}");
    assert!(notices[0].contains("rendering on"), "{err}");
    assert!(!err.to_lowercase().contains("error"), "{err}");
}
