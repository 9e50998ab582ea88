//! End-to-end tests of the `smcmr` binary: what a user sees on good and bad input, and
//! which stages re-run when a parameter changes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_smcmr"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("smcmr-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Asserts a clean failure: non-zero exit, a one-line `smcmr: error:` naming `needle`, no panic.
fn fails_with(o: &Output, needle: &str) {
    let e = stderr(o);
    assert!(!o.status.success(), "expected failure, got success: {e}");
    assert!(!e.contains("panicked"), "panic: {e}");
    let lines: Vec<&str> = e
        .lines()
        .filter(|l| l.starts_with("smcmr: error:"))
        .collect();
    assert_eq!(lines.len(), 1, "want one error line, got: {e}");
    assert!(
        lines[0].contains(needle),
        "error '{}' does not mention '{needle}'",
        lines[0]
    );
}

fn write(dir: &Path, name: &str, content: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p.display().to_string()
}

#[test]
fn help_lists_every_subcommand() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for c in [
        "segment",
        "info",
        "curvature",
        "affinity",
        "spectra",
        "sdf",
        "solve",
        "cluster",
        "evaluate",
        "psb",
        "export",
    ] {
        assert!(s.contains(c), "--help lacks {c}");
    }
    let o = run(&["segment", "--help"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("[default: 0.8]"));
}

#[test]
fn embedded_default_segments_into_three_balls() {
    let d = tmp("embedded");
    let out = d.join("out");
    let o = run(&["-q", "segment", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let seg = std::fs::read_to_string(out.join("snowman.seg")).unwrap();
    let labels: Vec<u32> = seg.lines().map(|l| l.parse().unwrap()).collect();
    let mut distinct = labels.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 3);
    // the three balls are stacked along y: faces at the bottom, middle and top of the
    // snowman must carry three different labels, each shared by its whole region
    let (m, _) = pipeline::embedded::default_mesh();
    let region = |lo: f64, hi: f64| -> Vec<u32> {
        let mut v: Vec<u32> = m
            .triangles
            .iter()
            .zip(&labels)
            .filter(|(t, _)| {
                let y = t.iter().map(|&i| m.vertices[i as usize][1]).sum::<f64>() / 3.0;
                y > lo && y < hi
            })
            .map(|(_, &l)| l)
            .collect();
        v.sort();
        v.dedup();
        v
    };
    let (bottom, middle, top) = (region(-1.0, -0.3), region(1.2, 1.7), region(2.7, 3.0));
    assert_eq!(
        (bottom.len(), middle.len(), top.len()),
        (1, 1, 1),
        "{bottom:?} {middle:?} {top:?}"
    );
    assert!(bottom[0] != middle[0] && middle[0] != top[0] && bottom[0] != top[0]);
    for f in [
        "snowman.ply",
        "snowman.vtp",
        "snowman.vtu",
        "snowman.obj",
        "snowman.mtl",
        "snowman.png",
        "snowman.json",
        "snowman.vlabels",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("snowman.json")).unwrap()).unwrap();
    assert_eq!(rec["segments"], 3);
    let info = run(&["info", "--json", out.join("snowman.ply").to_str().unwrap()]);
    let r: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(r["components"], 1);
    assert_eq!(r["boundary_edges"], 0);
}

#[test]
fn bad_input_is_one_line_and_no_output() {
    let d = tmp("bad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(String, &str)> = vec![
        (write(&d, "empty.off", b""), "empty.off: file is empty"),
        (write(&d, "magic.off", b"PFF\n3 1 0\n"), "expected 'OFF'"),
        (
            write(&d, "trunc.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n"),
            "truncated",
        ),
        (
            write(
                &d,
                "nan.off",
                b"OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n",
            ),
            "not finite",
        ),
        (
            write(
                &d,
                "range.off",
                b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
            ),
            "out of range",
        ),
        (
            write(&d, "huge.off", b"OFF\n4000000000 4000000000 0\n0 0 0\n"),
            "vertex count 4000000000",
        ),
        (
            write(&d, "huge2.off", b"OFF\n2000000000 4000000000 0\n0 0 0\n"),
            "truncated",
        ),
        (write(&d, "mesh.xyz", b"solid"), "unknown mesh extension"),
        (write(&d, "mesh.stl", b"solid"), "mesh.stl: line 1"),
        (d.display().to_string(), "is a directory"),
        (d.join("missing.off").display().to_string(), "missing.off"),
    ];
    for (path, needle) in &cases {
        fails_with(&run(&["segment", path, "-o", o]), needle);
        fails_with(&run(&["info", path]), needle);
    }
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "bad input left output files"
    );
    let good = write(
        &d,
        "tri.off",
        b"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n",
    );
    fails_with(
        &run(&["segment", &good, "-o", o, "--p", "nan"]),
        "--p must be a finite number",
    );
    fails_with(
        &run(&["segment", &good, "-o", o, "--p", "3"]),
        "--p must be in (0, 2]",
    );
    fails_with(
        &run(&["segment", &good, "-o", o, "-k", "0"]),
        "-k must be between 1 and 1000",
    );
    fails_with(
        &run(&["segment", &good, "-o", o, "--cone", "200"]),
        "--cone",
    );
    // a damaged artifact is named
    let art = write(&d, "bad.art", b"SMCMRART\x01\0\0\0\x05\0\0\0{}xxx");
    fails_with(
        &run(&["export", &art, "-o", d.join("x.npy").to_str().unwrap()]),
        "bad.art",
    );
}

fn cache_line(o: &Output) -> String {
    stderr(o)
        .lines()
        .find(|l| l.starts_with("cache:"))
        .unwrap_or_default()
        .to_string()
}

/// Counts `(computed, reused)` of one stage from the `-v` cache line.
fn count(line: &str, stage: &str) -> (usize, usize) {
    let i = line
        .find(&format!("{stage} "))
        .unwrap_or_else(|| panic!("{stage} not in {line}"));
    let rest = &line[i + stage.len() + 1..];
    let nums: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '/')
        .collect();
    let (a, b) = nums.split_once('/').unwrap();
    (a.parse().unwrap(), b.parse().unwrap())
}

#[test]
fn ply_is_ascii_by_default_and_binary_on_request() {
    let d = tmp("ply");
    for (flag, format) in [
        (None, "ascii"),
        (Some("--ply-binary"), "binary_little_endian"),
    ] {
        let o = d.join(format);
        let mut args = vec!["segment", "-o", o.to_str().unwrap(), "-q"];
        args.extend(flag);
        let r = run(&args);
        assert!(r.status.success(), "{}", stderr(&r));
        let ply = std::fs::read(o.join("snowman.ply")).unwrap();
        let want = format!("ply\nformat {format} 1.0\n");
        assert!(ply.starts_with(want.as_bytes()), "{format}");
        // both hold the same mesh and labels
        let m = mesh_io::ply::parse("snowman.ply", &ply).unwrap();
        assert_eq!(
            m.n_triangles(),
            pipeline::embedded::default_mesh().0.n_triangles()
        );
    }
    let r = run(&["segment", "--seg-only", "--ply-binary"]);
    assert!(
        !r.status.success() && stderr(&r).contains("'--ply-binary'"),
        "{}",
        stderr(&r)
    );
}

#[test]
fn crease_refine_reruns_only_the_labels_stage() {
    let d = tmp("refine");
    let cache = d.join("cache");
    let odir = d.join("o");
    let go = |extra: &[&str]| {
        let mut a = vec![
            "-v",
            "segment",
            "-o",
            odir.to_str().unwrap(),
            "--cache",
            cache.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let rec = std::fs::read_to_string(odir.join("snowman.json")).unwrap();
        (cache_line(&o), rec)
    };
    let (first, rec) = go(&[]);
    assert_eq!(count(&first, "labels"), (1, 0), "{first}");
    assert!(rec.contains(r#""refine": "crease""#), "{rec}");
    assert!(rec.contains(r#""refine_lambda": 4.0"#), "{rec}");
    for extra in [
        &["--refine-lambda", "8"][..],
        &["--crease-angle", "20"],
        &["--refine", "none"],
    ] {
        let (line, _) = go(extra);
        for s in ["spectra", "sdf", "solve", "cluster"] {
            assert_eq!(count(&line, s).0, 0, "{extra:?} re-ran {s}: {line}");
        }
        assert_eq!(count(&line, "labels"), (1, 0), "{extra:?}: {line}");
    }
    // back to the default: everything reused
    let (again, _) = go(&[]);
    assert!(again.starts_with("cache: 0 computed"), "{again}");
    // the parameters of the refinement are refused without it
    fails_with(
        &run(&["segment", "--refine", "none", "--refine-lambda", "2"]),
        "--refine-lambda has no effect here: it is read by --refine crease only",
    );
    for (bad, flag) in [
        ("--refine-lambda=-1", "--refine-lambda"),
        ("--crease-angle=0", "--crease-angle"),
        ("--crease-angle=nan", "--crease-angle"),
    ] {
        let o = run(&["segment", bad, "-o", odir.to_str().unwrap()]);
        fails_with(&o, flag);
    }
}

#[test]
fn cache_reruns_only_what_changed() {
    let d = tmp("cache");
    let cache = d.join("cache");
    let mesh = d.join("m.off");
    let (m, _) = pipeline::embedded::default_mesh();
    std::fs::write(&mesh, mesh_io::off::to_string(&m)).unwrap();
    let odir = d.join("o");
    let base = |extra: &[&str]| {
        let mut a = vec![
            "-v",
            "segment",
            mesh.to_str().unwrap(),
            "-o",
            odir.to_str().unwrap(),
            "--seg-only",
            "--cache",
            cache.to_str().unwrap(),
            "--feature",
            "spectral",
        ];
        a.extend_from_slice(extra);
        let o = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        cache_line(&o)
    };
    let first = base(&["-k", "3"]);
    assert_eq!(count(&first, "spectra"), (1, 0), "{first}");
    let k4 = base(&["-k", "4"]);
    assert_eq!(count(&k4, "spectra"), (0, 1), "{k4}");
    assert_eq!(count(&k4, "solve"), (0, 1), "{k4}");
    assert_eq!(count(&k4, "cluster"), (1, 0), "{k4}");
    let p = base(&["-k", "4", "--p", "0.9"]);
    assert_eq!(count(&p, "spectra"), (0, 1), "{p}");
    assert_eq!(count(&p, "solve"), (1, 0), "{p}");
    // rewriting the same bytes (new mtime) re-runs nothing
    std::fs::write(&mesh, mesh_io::off::to_string(&m)).unwrap();
    let t = base(&["-k", "4", "--p", "0.9"]);
    assert!(t.starts_with("cache: 0 computed"), "{t}");
    // a damaged entry is detected by its digest and rebuilt
    for e in std::fs::read_dir(&cache).unwrap() {
        let p = e.unwrap().path();
        let b = std::fs::read(&p).unwrap();
        let a = artifact::Artifact::from_bytes("x", &b).unwrap();
        if a.header.stage == "spectra" {
            let mut b = b.clone();
            let n = b.len();
            b[n - 3] ^= 0xff;
            std::fs::write(&p, b).unwrap();
        }
    }
    let o = run(&[
        "-v",
        "segment",
        mesh.to_str().unwrap(),
        "-o",
        d.join("o").to_str().unwrap(),
        "--seg-only",
        "--cache",
        cache.to_str().unwrap(),
        "--feature",
        "spectral",
        "-k",
        "4",
        "--p",
        "0.9",
    ]);
    assert!(
        stderr(&o).contains("damaged cache entry rebuilt"),
        "{}",
        stderr(&o)
    );
    assert_eq!(count(&cache_line(&o), "spectra"), (1, 0));
}

#[test]
fn stages_chain_through_artifacts_and_export() {
    let d = tmp("stages");
    let mesh = d.join("m.off");
    let (m, _) = pipeline::embedded::default_mesh();
    std::fs::write(&mesh, mesh_io::off::to_string(&m)).unwrap();
    let ms = mesh.to_str().unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    assert!(run(&["curvature", ms, "-o", &p("H.art")]).status.success());
    assert!(run(&[
        "spectra",
        ms,
        "--curvature",
        &p("H.art"),
        "--eigs",
        "8",
        "-o",
        &p("E.art")
    ])
    .status
    .success());
    assert!(run(&[
        "solve",
        ms,
        "--spectra",
        &p("E.art"),
        "-d",
        "3",
        "-o",
        &p("U.art")
    ])
    .status
    .success());
    let o = run(&[
        "cluster",
        ms,
        "--u",
        &p("U.art"),
        "-k",
        "3",
        "-o",
        &p("L.art"),
        "--seg",
        &p("m.seg"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(p("m.seg")).unwrap().lines().count(),
        m.n_triangles()
    );
    assert!(run(&["export", &p("E.art"), "-o", &p("X.npy")])
        .status
        .success());
    let npy = std::fs::read(p("X.npy")).unwrap();
    let hl = u16::from_le_bytes([npy[8], npy[9]]) as usize;
    assert!(std::str::from_utf8(&npy[10..10 + hl])
        .unwrap()
        .contains(&format!("({}, 8)", m.n_vertices())));
    assert_eq!(npy.len(), 10 + hl + m.n_vertices() * 8 * 8);
    assert!(Path::new(&p("X.eigenvalues.npy")).is_file());
    assert!(run(&["affinity", ms, "-o", &p("L.art")]).status.success());
    assert!(run(&["export", &p("L.art"), "-o", &p("L.mtx")])
        .status
        .success());
    assert!(std::fs::read_to_string(p("L.mtx"))
        .unwrap()
        .starts_with("%%MatrixMarket matrix coordinate real general"));
    // an artifact from another mesh is refused
    let other = d.join("o.off");
    std::fs::write(
        &other,
        mesh_io::off::to_string(&pipeline::embedded::snowman(40, 24)),
    )
    .unwrap();
    fails_with(
        &run(&[
            "spectra",
            other.to_str().unwrap(),
            "--curvature",
            &p("H.art"),
            "-o",
            &p("E2.art"),
        ]),
        "another mesh",
    );
    // the SDF stage and its export
    // per vertex by default (what segment uses), per face with --faces
    assert!(run(&["sdf", ms, "--rays", "10", "-o", &p("S.art")])
        .status
        .success());
    assert!(run(&["export", &p("S.art"), "-o", &p("s.csv")])
        .status
        .success());
    assert_eq!(
        std::fs::read_to_string(p("s.csv")).unwrap().lines().count(),
        m.n_vertices() + 1
    );
    assert!(
        run(&["sdf", ms, "--faces", "--rays", "10", "-o", &p("SF.art")])
            .status
            .success()
    );
    assert!(run(&[
        "export",
        &p("SF.art"),
        "--field",
        "normalized",
        "-o",
        &p("sf.csv")
    ])
    .status
    .success());
    let sf = std::fs::read_to_string(p("sf.csv")).unwrap();
    assert_eq!(sf.lines().count(), m.n_triangles() + 1);
    assert!(sf
        .lines()
        .skip(1)
        .all(|l| (0.0..=1.0).contains(&l.parse::<f64>().unwrap())));
    let o = run(&[
        "evaluate",
        &p("m.seg"),
        "--human",
        &p("m.seg"),
        "--mesh",
        ms,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["scores"]["ri_error"], 0.0);
}

/// Writes a small manifest over the fixtures into `dir` and returns its path.
fn demo_manifest(dir: &Path, cache: &Path, out: &str) -> PathBuf {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let text = format!(
        "name = \"t\"\nk = \"params\"\n[meshes]\npaths = [\"{}/snowman.off\", \"{}/dumbbell.ply\", \"{}/cube.obj\"]\n[params]\nd = 3\n[sweep]\nk = [2, 3]\np = [0.8, 1.0]\n[output]\ndir = \"{out}\"\ncache = \"{}\"\nall_outputs = false\n",
        fixtures.display(),
        fixtures.display(),
        fixtures.display(),
        cache.display()
    );
    let p = dir.join(format!("{out}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn seg_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = Vec::new();
    for var in std::fs::read_dir(dir).unwrap() {
        let var = var.unwrap().path();
        if !var.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(var.join("meshes")).unwrap() {
            let f = f.unwrap().path();
            if f.extension().is_some_and(|e| e == "seg") {
                v.push((
                    f.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&f).unwrap(),
                ));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn manifest_runs_are_reproducible_concurrent_safe_and_shardable() {
    let d = tmp("manifest");
    let cache = d.join("cache");
    // two processes on one cache at once
    let m1 = demo_manifest(&d, &cache, "a");
    let m2 = demo_manifest(&d, &cache, "b");
    let c1 = bin()
        .args(["-q", "run", m1.to_str().unwrap()])
        .spawn()
        .unwrap();
    let c2 = bin()
        .args(["-q", "run", m2.to_str().unwrap()])
        .spawn()
        .unwrap();
    assert!(c1.wait_with_output().unwrap().status.success());
    assert!(c2.wait_with_output().unwrap().status.success());
    // every cache entry is intact and no temporary file is left
    let mut n = 0;
    for e in std::fs::read_dir(&cache).unwrap() {
        let p = e.unwrap().path();
        assert!(
            p.extension().is_some_and(|x| x == "art"),
            "stray file {}",
            p.display()
        );
        artifact::Artifact::read(&p).unwrap_or_else(|e| panic!("{e}"));
        n += 1;
    }
    assert!(n > 10);
    // same labels bit for bit in both runs
    let a = seg_files(&d.join("a"));
    let b = seg_files(&d.join("b"));
    assert_eq!(a.len(), 12);
    assert_eq!(a, b);
    // status says fresh without running anything
    let o = run(&["status", m1.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("12 fresh, 0 stale, 0 missing"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // shards over a fresh cache: 0/2 then 1/2, then report merges; same labels
    let cache2 = d.join("cache2");
    let m3 = demo_manifest(&d, &cache2, "c");
    let o = run(&["status", m3.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 fresh, 0 stale, 12 missing"));
    assert!(run(&["-q", "run", m3.to_str().unwrap(), "--shard", "0/2"])
        .status
        .success());
    let o = run(&["status", m3.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("6 fresh"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(run(&["-q", "run", m3.to_str().unwrap(), "--shard", "1/2"])
        .status
        .success());
    let o = run(&["report", m3.to_str().unwrap()]);
    assert!(o.status.success());
    assert_eq!(
        seg_files(&d.join("c")),
        a.iter()
            .map(|(n, s)| (n.clone(), s.clone()))
            .collect::<Vec<_>>()
    );
    let per_mesh = std::fs::read_to_string(d.join("c/k2_p0.8/per_mesh.tsv")).unwrap();
    assert_eq!(per_mesh.lines().count(), 4, "{per_mesh}");
    assert!(d.join("c/provenance.json").is_file());
    // clean keeps what manifest a references, removes the rest
    let extra = cache.join("0000.art");
    std::fs::write(&extra, b"junk").unwrap();
    assert!(run(&["-q", "clean", m1.to_str().unwrap()]).status.success());
    assert!(!extra.exists());
    assert!(run(&["status", m1.to_str().unwrap()])
        .stdout
        .windows(7)
        .any(|w| w == b"12 fres"));
    // bad manifests are one-line errors
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[params]\np = 7\n[meshes]\npaths = [\"x.off\"]\n").unwrap();
    fails_with(
        &run(&["run", bad.to_str().unwrap()]),
        "--p must be in (0, 2]",
    );
    std::fs::write(&bad, "[params]\nfoo = 1\n").unwrap();
    fails_with(&run(&["run", bad.to_str().unwrap()]), "bad.toml");
    std::fs::write(&bad, "[meshes]\npaths = [\"nothing-*.off\"]\n").unwrap();
    fails_with(&run(&["run", bad.to_str().unwrap()]), "matches no file");
}

/// `--ray-backend embree`: in a build without the `embree` feature a one-line error and
/// no output file; with it, the same SDF fields as the built-in BVH up to `f32` rounding.
#[test]
fn ray_backend_embree_works_or_says_how_to_get_it() {
    let d = tmp("embree");
    let mesh = d.join("m.off");
    let (m, _) = pipeline::embedded::default_mesh();
    std::fs::write(&mesh, mesh_io::off::to_string(&m)).unwrap();
    let ms = mesh.to_str().unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    let o = run(&["sdf", ms, "--ray-backend", "embree", "-o", &p("E.art")]);
    let s = run(&[
        "segment",
        ms,
        "--feature",
        "sdf",
        "--ray-backend",
        "embree",
        "-o",
        &p("seg"),
    ]);
    if !cfg!(feature = "embree") {
        fails_with(&o, "--features embree");
        fails_with(&s, "--features embree");
        assert!(!d.join("E.art").exists() && !d.join("seg").exists());
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(s.status.success(), "{}", stderr(&s));
    assert!(run(&["sdf", ms, "-o", &p("B.art")]).status.success());
    let field = |a: &str| {
        let art = artifact::Artifact::read(Path::new(&p(a))).unwrap();
        match art.payload {
            // the raw per-vertex SDF
            artifact::Payload::Fields(f) => f[0].channel(0).to_vec(),
            _ => panic!("{a}: not a fields artifact"),
        }
    };
    let (e, b) = (field("E.art"), field("B.art"));
    assert_eq!(e.len(), b.len());
    assert!(e
        .iter()
        .zip(&b)
        .all(|(x, y)| (x - y).abs() <= 1e-3 * y.abs()));
}

/// The embedded snowman as a file, for tests that need a path.
fn snowman_file(d: &Path) -> String {
    let (m, _) = pipeline::embedded::default_mesh();
    write(d, "snow.off", mesh_io::off::to_string(&m).as_bytes())
}

fn usage_error(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "not a usage error: {}", stderr(o));
    assert!(stderr(o).contains(needle), "{}", stderr(o));
}

#[test]
fn k_means_parts_everywhere_and_the_two_sigmas_have_two_names() {
    let d = tmp("names");
    let ms = snowman_file(&d);
    let e = d.join("E.art").display().to_string();
    // -k is no longer the eigenpair count of `spectra`; --eigs is
    usage_error(&run(&["spectra", &ms, "-k", "8", "-o", &e]), "'-k'");
    assert!(run(&["spectra", &ms, "--eigs", "6", "-o", &e])
        .status
        .success());
    // --sigma is gone: the affinity's and the boundary weights' sigma have their own flags
    usage_error(&run(&["segment", &ms, "--sigma", "5"]), "--sigma");
    let o = d.join("o").display().to_string();
    assert!(run(&[
        "segment",
        &ms,
        "--boundary-sigma",
        "5",
        "--affinity-sigma",
        "0.4",
        "--seg-only",
        "-o",
        &o
    ])
    .status
    .success());
}

#[test]
fn flags_that_do_not_apply_are_errors_that_say_why() {
    let d = tmp("inapplicable");
    let ms = snowman_file(&d);
    let o = d.join("o").display().to_string();
    let seg = |extra: &[&str]| {
        let mut a = vec!["segment", ms.as_str(), "--seg-only", "-o", o.as_str()];
        a.extend_from_slice(extra);
        run(&a)
    };
    fails_with(
        &seg(&["--feature", "spectral", "--rays", "10"]),
        "--rays has no effect here",
    );
    fails_with(
        &seg(&["--feature", "sdf", "-d", "3"]),
        "-d has no effect here",
    );
    fails_with(
        &seg(&["--feature", "sdf", "--affinity-sigma", "0.3"]),
        "--affinity-sigma has no effect here",
    );
    fails_with(&seg(&["--seeds", "1,2"]), "--method seeded only");
    fails_with(
        &seg(&[
            "--feature",
            "spectral",
            "--method",
            "dp",
            "-d",
            "1",
            "--restarts",
            "3",
        ]),
        "k-means only",
    );
    fails_with(
        &seg(&["--outer", "5", "--scheme", "exact"]),
        "--scheme irls only",
    );
    fails_with(&seg(&["--max-iter", "5"]), "--scheme pfb and exact only");
    fails_with(
        &seg(&["--cleanup", "none", "--min-area", "0.1"]),
        "--min-area has no effect here",
    );
    // cluster from a given u*: no step-1 flag applies; from the mesh alone, the feature's do
    let u = d.join("U.art").display().to_string();
    assert!(run(&["solve", &ms, "-o", &u]).status.success());
    let l = d.join("L.art").display().to_string();
    fails_with(
        &run(&["cluster", &ms, "--u", &u, "--alpha", "99", "-o", &l]),
        "--alpha has no effect here",
    );
    fails_with(
        &run(&[
            "cluster",
            &ms,
            "--feature",
            "spectral",
            "--alpha",
            "99",
            "--rays",
            "3",
            "-o",
            &l,
        ]),
        "--rays has no effect here",
    );
    fails_with(
        &run(&["solve", &ms, "--spectra", &u, "-o", &l]),
        "expected a spectra artifact",
    );
    // nothing was written by a refused request
    assert!(!Path::new(&l).exists());
}

#[test]
fn seeded_clustering_takes_k_from_the_seeds() {
    let d = tmp("seeded");
    let ms = snowman_file(&d);
    let o = d.join("o");
    let os = o.display().to_string();
    fails_with(
        &run(&[
            "segment", &ms, "--method", "seeded", "--seeds", "1,2", "-k", "4", "-o", &os,
        ]),
        "2 seeds given, but K = 4",
    );
    let r = run(&[
        "segment",
        &ms,
        "--method",
        "seeded",
        "--seeds",
        "0,700,1400",
        "-o",
        &os,
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.join("snow.json")).unwrap()).unwrap();
    assert_eq!(rec["k"], 3);
}

#[test]
fn a_part_count_other_than_k_is_said() {
    let d = tmp("count");
    let o = d.join("o").display().to_string();
    // the snowman has three balls: twelve parts over 1 % of the area each are not there
    let r = run(&["segment", "-k", "12", "--seg-only", "-o", &o]);
    assert!(r.status.success(), "{}", stderr(&r));
    let out = stderr(&r);
    let seg = std::fs::read_to_string(d.join("o").join("snowman.seg")).unwrap();
    let parts: std::collections::BTreeSet<&str> = seg.lines().collect();
    if parts.len() != 12 {
        assert!(
            out.contains(&format!("{} parts for K = 12", parts.len())),
            "{out}"
        );
    } else {
        assert!(!out.contains("parts for K"), "{out}");
    }
}

#[test]
fn verbosity_levels_differ() {
    let d = tmp("verbose");
    let o = d.join("o").display().to_string();
    let v = stderr(&run(&["-v", "segment", "--seg-only", "-o", &o]));
    let vv = stderr(&run(&["-vv", "segment", "--seg-only", "-o", &o]));
    // -v: one timestamped line per stage; -vv: also the solver's per-channel log
    let stage_line = |s: &str, stage: &str| {
        s.lines().any(|l| {
            l.len() > 13
                && l.as_bytes()[2] == b':'
                && l.as_bytes()[8] == b'.'
                && l.contains(&format!(": {stage}"))
        })
    };
    for st in [
        "curvature",
        "affinity",
        "spectra",
        "solve",
        "cluster",
        "labels",
    ] {
        assert!(stage_line(&v, st), "-v lacks the {st} line:\n{v}");
    }
    assert!(!v.contains("solve channel"), "{v}");
    assert!(vv.contains("solve channel 0:"), "{vv}");
}

#[test]
fn every_stage_runs_from_the_mesh_alone() {
    let d = tmp("alone");
    let ms = snowman_file(&d);
    let cache = d.join("cache").display().to_string();
    for (stage, extra) in [
        ("curvature", vec![]),
        ("affinity", vec![]),
        ("spectra", vec!["--eigs", "6"]),
        ("sdf", vec!["--rays", "8"]),
        ("solve", vec!["-d", "4"]),
        ("cluster", vec!["-k", "3"]),
    ] {
        let out = d.join(format!("{stage}.art")).display().to_string();
        let mut a = vec![
            stage,
            ms.as_str(),
            "-o",
            out.as_str(),
            "--cache",
            cache.as_str(),
        ];
        a.extend(extra);
        let r = run(&a);
        assert!(r.status.success(), "{stage}: {}", stderr(&r));
        let art = artifact::Artifact::read(Path::new(&out)).unwrap();
        let want = if stage == "cluster" { "labels" } else { stage };
        assert_eq!(art.header.stage, want);
    }
    // solve in SDF mode from the mesh alone, then the same from the cached SDF
    let u = d.join("usdf.art").display().to_string();
    assert!(run(&[
        "solve",
        &ms,
        "--feature",
        "sdf",
        "-o",
        &u,
        "--cache",
        &cache
    ])
    .status
    .success());
}

#[test]
fn records_hold_every_effective_parameter() {
    let d = tmp("records");
    let o = d.join("o");
    let r = run(&["segment", "--feature", "sdf", "-o", o.to_str().unwrap()]);
    assert!(r.status.success(), "{}", stderr(&r));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.join("snowman.json")).unwrap()).unwrap();
    for n in pipeline::params::NAMES {
        assert!(
            !rec["params"][*n].is_null(),
            "params.{n} is null: {}",
            rec["params"]
        );
    }
    assert_eq!(rec["params"]["alpha"], 1.0);
    assert_eq!(rec["params"]["method"], "dp");
    assert_eq!(rec["params"]["cleanup"], "k");
    assert_eq!(rec["params"]["k"], 3);
}

#[test]
fn provenance_holds_effective_parameters_and_manifests_warn_on_unread_ones() {
    let d = tmp("prov");
    let m = demo_manifest(&d, &d.join("cache"), "res");
    // a parameter no variant reads is a warning in a manifest (an error on the command line)
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replace("[params]\nd = 3\n", "[params]\nd = 3\nmax_iter = 12\n");
    std::fs::write(&m, text).unwrap();
    let r = run(&["run", m.to_str().unwrap()]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("warning: [params] max_iter has no effect here"),
        "{}",
        stderr(&r)
    );
    let prov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("res/provenance.json")).unwrap())
            .unwrap();
    let vars = prov["variants"].as_array().unwrap();
    assert_eq!(vars.len(), 4);
    for v in vars {
        for n in pipeline::params::NAMES {
            // spectral+sdf (the default) has one alpha per part, listed beside
            if *n == "alpha" && v["params"]["feature"] == "spectral+sdf" {
                assert_eq!(v["alpha_by_part"]["spectral"], 10.0);
                assert_eq!(v["alpha_by_part"]["sdf"], 1.0);
                continue;
            }
            assert!(
                !v["params"][*n].is_null(),
                "{}: params.{n} is null",
                v["name"]
            );
        }
    }
}

#[test]
fn psb_k_fixes_k_for_every_mesh() {
    let Some(psb) = std::env::var_os("SMCMR_PSB")
        .map(PathBuf::from)
        .filter(|p| p.join("off").is_dir())
    else {
        eprintln!("skipped: SMCMR_PSB is not set to the unpacked benchmark");
        return;
    };
    let d = tmp("psbk");
    let out = d.join("o");
    let r = run(&[
        "-q",
        "psb",
        "--psb",
        psb.to_str().unwrap(),
        "--ids",
        "3,18",
        "-k",
        "5",
        "--feature",
        "sdf",
        "--no-eval",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let t = std::fs::read_to_string(out.join("base/per_mesh.tsv")).unwrap();
    let ks: Vec<&str> = t
        .lines()
        .skip(1)
        .map(|l| l.split('\t').nth(2).unwrap())
        .collect();
    assert_eq!(ks, ["5", "5"], "{t}");
}

#[test]
fn a_closed_stdout_ends_quietly() {
    // `smcmr ... | head -1`: the reader goes away before the output is written
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let mut child = bin()
        .args(["info", fixtures.join("dumbbell.ply").to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(o.status.success(), "{err}");
}

#[test]
fn the_combined_feature_reuses_both_modes_cached_stages() {
    let d = tmp("combined");
    let ms = snowman_file(&d);
    let cache = d.join("cache").display().to_string();
    let o = d.join("o").display().to_string();
    let seg = |extra: &[&str]| {
        let mut a = vec![
            "-v",
            "segment",
            &ms,
            "-k",
            "3",
            "--seg-only",
            "--cache",
            &cache,
            "-o",
            &o,
        ];
        a.extend_from_slice(extra);
        let r = run(&a);
        assert!(r.status.success(), "{}", stderr(&r));
        cache_line(&r)
    };
    // the single modes with the combination's d, rays and outer (its defaults differ)
    seg(&["--feature", "spectral", "-d", "6", "--outer", "2"]);
    seg(&["--feature", "sdf", "--rays", "10", "--outer", "2"]);
    // the combination computes no eigenpairs and casts no rays; it solves both parts in
    // one artifact (their channels share the CG blocks)
    let c = seg(&["--feature", "spectral+sdf"]);
    assert_eq!(count(&c, "spectra"), (0, 1), "{c}");
    assert_eq!(count(&c, "sdf"), (0, 1), "{c}");
    assert_eq!(count(&c, "solve"), (1, 0), "{c}");
    assert_eq!(count(&c, "cluster"), (1, 0), "{c}");
    // and a new SDF weight re-runs step 2 only
    let r = run(&[
        "-v",
        "segment",
        &ms,
        "--sdf-weight",
        "2",
        "-k",
        "3",
        "--seg-only",
        "--cache",
        &cache,
        "-o",
        &o,
    ]);
    let c = cache_line(&r);
    assert_eq!(count(&c, "solve"), (0, 1), "{c}");
    assert_eq!(count(&c, "cluster"), (1, 0), "{c}");
}

#[test]
fn k_auto_and_k_range_agree_with_fixed_k_and_share_step_1() {
    let d = tmp("autok");
    let ms = snowman_file(&d);
    let cache = d.join("cache").display().to_string();
    let out = |name: &str| d.join(name).display().to_string();
    let ok = |args: &[&str]| {
        let o = run(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        o
    };
    // -k auto: the chosen K is logged (-v), recorded, and is the snowman's three balls
    let o = ok(&[
        "-v",
        "segment",
        &ms,
        "-k",
        "auto",
        "--cache",
        &cache,
        "-o",
        &out("a"),
    ]);
    let e = stderr(&o);
    assert!(e.contains("K auto = 3 (min over K = 2..12"), "{e}");
    assert!(e.contains("3 parts (K = 3, auto)"), "{e}");
    assert_eq!(count(&cache_line(&o), "cluster"), (11, 0), "{e}");
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("a/snow.json")).unwrap()).unwrap();
    assert_eq!(rec["k"], 3);
    assert_eq!(rec["k_auto"]["k"], 3);
    assert_eq!(rec["params"]["k"], "auto");
    assert_eq!(rec["k_auto"]["score"].as_array().unwrap().len(), 12);
    // -k 3 is the same result, from the entries -k auto left: step 1 and 2 all cached
    let o = ok(&[
        "-v",
        "segment",
        &ms,
        "-k",
        "3",
        "--cache",
        &cache,
        "-o",
        &out("f3"),
    ]);
    let line = cache_line(&o);
    assert!(line.starts_with("cache: 0 computed"), "{line}");
    let bytes = |p: &str| std::fs::read(d.join(p)).unwrap();
    for ext in ["seg", "vlabels", "ply", "vtp", "obj"] {
        assert_eq!(
            bytes(&format!("a/snow.{ext}")),
            bytes(&format!("f3/snow.{ext}")),
            "{ext}"
        );
    }
    // the cluster stage alone picks the same K
    let o = ok(&[
        "-v",
        "cluster",
        &ms,
        "-k",
        "auto",
        "--cache",
        &cache,
        "-o",
        &out("L.art"),
        "--seg",
        &out("c.seg"),
    ]);
    assert!(stderr(&o).contains("K auto = 3"), "{}", stderr(&o));
    assert_eq!(bytes("c.seg"), bytes("a/snow.seg"));

    // --k-range without a cache: step 1 once (as many solve/spectra/sdf runs as one K),
    // step 2 per K, every K's files, each bit for bit the single-K run's
    let single = ok(&[
        "-v",
        "segment",
        &ms,
        "-k",
        "2",
        "-o",
        &out("s2"),
        "--seg-only",
    ]);
    let range = ok(&["-v", "segment", &ms, "--k-range", "2..4", "-o", &out("r")]);
    let (l1, lr) = (cache_line(&single), cache_line(&range));
    for stage in ["spectra", "sdf", "solve"] {
        assert_eq!(
            count(&lr, stage),
            count(&l1, stage),
            "{stage}: {lr} vs {l1}"
        );
    }
    assert_eq!(count(&lr, "cluster"), (3, 0), "{lr}");
    assert_eq!(count(&lr, "labels"), (3, 0), "{lr}");
    for k in 2..=4 {
        let f = ok(&[
            "segment",
            &ms,
            "-k",
            &k.to_string(),
            "--cache",
            &cache,
            "-o",
            &out(&format!("k{k}")),
        ]);
        drop(f);
        for ext in ["seg", "vlabels", "ply", "vtp", "vtu", "mtl", "png"] {
            assert_eq!(
                bytes(&format!("r/snow.k{k}.{ext}")),
                bytes(&format!("k{k}/snow.{ext}")),
                "K {k} .{ext}"
            );
        }
        // the OBJ names its material file, which carries the K
        let obj = String::from_utf8(bytes(&format!("r/snow.k{k}.obj"))).unwrap();
        assert_eq!(
            obj.replace(&format!("snow.k{k}.mtl"), "snow.mtl")
                .into_bytes(),
            bytes(&format!("k{k}/snow.obj")),
            "K {k} .obj"
        );
        let rec: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(format!("r/snow.k{k}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(rec["k"], k);
    }
    assert!(!d.join("r/snow.seg").exists());

    // a manifest with k = "auto": K_auto beside k_mode in the per-mesh table, and in provenance
    let m = write(
        &d,
        "m.toml",
        format!(
            "k = \"auto\"\n[meshes]\npaths = [\"snow.off\"]\n[output]\ndir = \"runs\"\ncache = \"{cache}\"\nall_outputs = false\n"
        )
        .as_bytes(),
    );
    ok(&["run", &m]);
    let pm = std::fs::read_to_string(d.join("runs/base/per_mesh.tsv")).unwrap();
    assert!(
        pm.starts_with("id\tcategory\tk_auto\tk_mode\tsegments"),
        "{pm}"
    );
    assert!(pm.contains("snow\t-\t3\t-\t3\t"), "{pm}");
    let prov = std::fs::read_to_string(d.join("runs/provenance.json")).unwrap();
    let prov: serde_json::Value = serde_json::from_str(&prov).unwrap();
    assert_eq!(prov["k_auto_chosen"]["base"]["snow"], 3);

    // bad input: one line, non-zero, no panic
    fails_with(
        &run(&[
            "segment", &ms, "-k", "auto", "--method", "seeded", "--seeds", "1,2",
        ]),
        "-k auto chooses K by clustering",
    );
    fails_with(
        &run(&["segment", &ms, "-k", "auto", "--k-max", "1"]),
        "--k-max must be between 2 and 1000, got 1",
    );
    fails_with(
        &run(&["segment", &ms, "-k", "4", "--k-max", "6"]),
        "--k-max has no effect here: it is read by -k auto only",
    );
    fails_with(
        &run(&[
            "segment",
            &ms,
            "--k-range",
            "2..3",
            "--method",
            "seeded",
            "--seeds",
            "1,2",
        ]),
        "--method seeded",
    );
    fails_with(&run(&["psb", "--k-range", "2..3"]), "needs --cache");
    usage_error(&run(&["segment", &ms, "--k-range", "5..2"]), "needs A <= B");
    usage_error(&run(&["segment", &ms, "-k", "many"]), "'auto'");
    usage_error(
        &run(&["segment", &ms, "-k", "3", "--k-range", "2..4"]),
        "cannot be used with",
    );
}

#[test]
fn two_meshes_of_one_name_are_refused_before_anything_is_written() {
    let d = tmp("same-stem");
    for sub in ["a", "b"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
        snowman_file(&d.join(sub));
    }
    let (a, b) = (d.join("a/snow.off"), d.join("b/snow.off"));
    let out = d.join("out");
    let (a, b, o) = (
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    fails_with(&run(&["segment", a, b, "-o", o]), "snow.off would write");
    fails_with(&run(&["segment", a, a, "-o", o]), "is given twice");
    assert!(!out.exists(), "nothing may be written");
    // one name in distinct folders is fine
    assert!(run(&["segment", a, "-o", o, "--seg-only"]).status.success());
    // a manifest: the same rule, named in the manifest's error
    let m = write(
        &d,
        "m.toml",
        b"name = \"m\"\nk = 3\n[meshes]\npaths = [\"a/snow.off\", \"b/snow.off\"]\n[output]\ndir = \"res\"\n",
    );
    fails_with(&run(&["run", &m]), "have the same name 'snow'");
    let m = write(
        &d,
        "m2.toml",
        b"name = \"m\"\nk = 3\n[meshes]\npaths = [\"a/*.off\", \"a/snow.off\"]\n[output]\ndir = \"res\"\n",
    );
    fails_with(&run(&["run", &m]), "is listed twice");
    assert!(!d.join("res").exists());
}
