//! The viewer's routes and checks on a fixture mesh: tokens, traversal, oversize requests,
//! parameter ranges, and step 2 through the server against `segment` (what `smcmr
//! segment` runs) with the same parameters.

use pipeline::params::{Cleanup, Feature, Method, Params};
use pipeline::{segment, stages, Cache};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use viewer::http::{parse_head, Response};
use viewer::{App, Config, Server};

const TOKEN: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name)
}

fn app_with(params: Params) -> App {
    App::new(Config {
        meshes: vec![stages::load_mesh(&fixture("snowman.off")).unwrap()],
        params,
        kmax: 12,
        cache: Cache::new(None).unwrap(),
        token: TOKEN.into(),
    })
    .unwrap()
}

/// One app for the tests that only read (step 1 computed once).
fn app() -> &'static App {
    static APP: OnceLock<App> = OnceLock::new();
    APP.get_or_init(|| app_with(Params::default()))
}

fn get(app: &App, target: &str) -> Response {
    let head = format!("GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    match parse_head(head.as_bytes()) {
        Ok(r) => app.handle(&r),
        Err(r) => Response::error(r.status, &r.msg),
    }
}

fn status(target: &str) -> u16 {
    get(app(), target).status
}

const SEG: &str = "/api/segment?mesh=0&feature=spectral&method=kmeans&cleanup=area";

#[test]
fn every_route_needs_the_token() {
    for path in [
        "/",
        "/viewer.js",
        "/api/meta",
        "/api/mesh?mesh=0",
        "/../../etc/passwd",
    ] {
        assert_eq!(status(path), 403, "{path}");
        let sep = if path.contains('?') { '&' } else { '?' };
        assert_eq!(status(&format!("{path}{sep}t=wrong")), 403, "{path}");
        let almost = format!("{}0", &TOKEN[..63]);
        assert_eq!(status(&format!("{path}{sep}t={almost}")), 403, "{path}");
    }
    let r = get(app(), &format!("/?t={TOKEN}"));
    assert_eq!(r.status, 200);
    assert!(r.text().contains(&format!("viewer.js?t={TOKEN}")));
    assert_eq!(status(&format!("/viewer.js?t={TOKEN}")), 200);
}

#[test]
fn nothing_reaches_the_file_system() {
    for path in [
        "/../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/..%2f..%2fetc%2fpasswd",
        "/api/../../etc/passwd",
        "/fixtures/snowman.off",
        "//etc/passwd",
    ] {
        assert_eq!(status(&format!("{path}?t={TOKEN}")), 404, "{path}");
    }
    for mesh in [
        "1",
        "-1",
        "99999999999999999999",
        "../x",
        "%2e%2e",
        "+0",
        "",
    ] {
        assert_eq!(
            status(&format!("/api/mesh?t={TOKEN}&mesh={mesh}")),
            400,
            "mesh={mesh}"
        );
    }
}

#[test]
fn parameters_out_of_range_are_400_with_one_line() {
    let t = format!("t={TOKEN}");
    for q in [
        format!("{SEG}&{t}&k=1"),
        format!("{SEG}&{t}&k=13"),
        format!("{SEG}&{t}&k=abc"),
        format!("{SEG}&{t}&k=3&k=4"),
        format!("{SEG}&{t}"),
        format!("{SEG}&{t}&k=3&extra=1"),
        format!("/api/segment?{t}&mesh=0&feature=spectral&method=seeded&cleanup=area&k=3"),
        format!("/api/segment?{t}&mesh=0&feature=curvy&method=kmeans&cleanup=area&k=3"),
        format!("/api/segment?{t}&mesh=0&feature=spectral&method=kmeans&cleanup=all&k=3"),
        format!("/api/segment?{t}&mesh=0&feature=spectral&method=dp&cleanup=area&k=3"),
        format!("/api/field?{t}&mesh=0&feature=spectral&field=f&channel=8"),
        format!("/api/field?{t}&mesh=0&feature=spectral&field=x&channel=0"),
        format!("/api/field?{t}&mesh=0&feature=spectral&field=H&channel=1"),
        format!(
            "/api/download?{t}&mesh=0&feature=spectral&method=kmeans&cleanup=area&k=3&format=exe"
        ),
    ] {
        let r = get(app(), &q);
        assert_eq!(r.status, 400, "{q}: {}", r.text());
        assert_eq!(r.text().lines().count(), 1, "{q}");
    }
    // dp on eight channels: the clustering's own message
    let r = get(
        app(),
        &format!("/api/segment?{t}&mesh=0&feature=spectral&method=dp&cleanup=area&k=3"),
    );
    assert!(r.text().contains("one channel"), "{}", r.text());
    let ok = get(
        app(),
        &format!("/api/field?{t}&mesh=0&feature=spectral&field=u&channel=7"),
    );
    assert_eq!(ok.status, 200);
    assert_eq!(ok.body.len(), 4 * 1506);
}

#[test]
fn binary_answers_have_the_documented_layout() {
    let m = get(app(), &format!("/api/mesh?t={TOKEN}&mesh=0"));
    let u32_at = |b: &[u8], o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let (n, t) = (u32_at(&m.body, 0) as usize, u32_at(&m.body, 4) as usize);
    assert_eq!((n, t), (1506, 3008));
    assert_eq!(m.body.len(), 8 + 12 * n + 12 * t);
    let s = get(
        app(),
        &format!("/api/segment?mesh=0&feature=spectral&method=kmeans&cleanup=k&t={TOKEN}&k=3"),
    );
    assert_eq!(s.status, 200, "{}", s.text());
    let l = u32_at(&s.body, 0) as usize;
    let json: serde_json::Value = serde_json::from_slice(&s.body[4..4 + l]).unwrap();
    let off = 4 + l.div_ceil(4) * 4;
    assert_eq!(s.body.len(), off + 2 * t);
    let legend = json["legend"].as_array().unwrap();
    assert_eq!(json["parts"], legend.len());
    assert!(legend.len() >= 2);
    let area: f64 = json["legend"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["area"].as_f64().unwrap())
        .sum();
    assert!((area - 1.0).abs() < 1e-9);
}

#[test]
fn step_2_through_the_server_equals_segment() {
    let cases = [
        (Feature::Spectral, Method::Kmeans, Cleanup::Area, 3),
        (Feature::Spectral, Method::Kmeans, Cleanup::None, 5),
        (Feature::Spectral, Method::Kmeans, Cleanup::K, 7),
    ];
    for (feature, method, cleanup, k) in cases {
        let p = Params {
            feature,
            method: Some(method),
            cleanup: Some(cleanup),
            k: Some(pipeline::params::KChoice::Fixed(k)),
            ..Params::default()
        };
        let input = stages::load_mesh(&fixture("snowman.off")).unwrap();
        let want =
            segment::segment(input, &p, None, None, &Cache::new(None).unwrap(), None).unwrap();
        let got = app().segment(0, feature, method, cleanup, k).unwrap();
        assert_eq!(got.face_labels, want.face_labels, "{p:?}");
        assert_eq!(got.vertex_labels, want.vertex_labels, "{p:?}");
        // and the .seg download is that file
        let m = serde_json::to_value(method).unwrap();
        let c = serde_json::to_value(cleanup).unwrap();
        let r = get(
            app(),
            &format!(
                "/api/download?t={TOKEN}&mesh=0&feature=spectral&method={}&cleanup={}&k={k}&format=seg",
                m.as_str().unwrap(),
                c.as_str().unwrap()
            ),
        );
        assert_eq!(r.status, 200);
        assert_eq!(r.text(), mesh_io::seg::to_string(&want.face_labels));
    }
}

#[test]
fn sdf_step_2_equals_segment_too() {
    let p = Params {
        feature: Feature::Sdf,
        rays: Some(8),
        k: Some(pipeline::params::KChoice::Fixed(3)),
        ..Params::default()
    };
    let app = app_with(p.clone());
    let input = stages::load_mesh(&fixture("snowman.off")).unwrap();
    let want = segment::segment(input, &p, None, None, &Cache::new(None).unwrap(), None).unwrap();
    let got = app
        .segment(0, Feature::Sdf, p.method(), p.cleanup(), 3)
        .unwrap();
    assert_eq!(got.face_labels, want.face_labels);
    for f in ["ply", "vtp"] {
        let r = get(
            &app,
            &format!(
                "/api/download?t={TOKEN}&mesh=0&feature=sdf&method=dp&cleanup=k&k=3&format={f}"
            ),
        );
        assert_eq!(r.status, 200, "{f}: {}", r.text());
        assert!(r.body.len() > 1000);
    }
}

fn raw(addr: std::net::SocketAddr, req: &[u8]) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    // the server may answer and close before it has read everything we send
    let _ = s.write_all(req);
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    out
}

#[test]
fn the_loopback_server_refuses_and_serves() {
    let server = Server::bind(app_with(Params::default()), 0).unwrap();
    let addr = server.addr().unwrap();
    assert!(addr.ip().is_loopback());
    assert!(server.url().unwrap().ends_with(&format!("/?t={TOKEN}")));
    let stop = server.stopper().unwrap();
    let th = std::thread::spawn(move || server.run());
    let status = |s: &str| s.split(' ').nth(1).unwrap_or("").to_string();
    let big = format!(
        "GET /?t={TOKEN} HTTP/1.1\r\nX: {}\r\n\r\n",
        "a".repeat(9000)
    );
    assert_eq!(status(&raw(addr, big.as_bytes())), "431");
    assert_eq!(status(&raw(addr, b"GET /api/meta HTTP/1.1\r\n\r\n")), "403");
    assert_eq!(
        status(&raw(addr, b"GET /../../etc/passwd HTTP/1.1\r\n\r\n")),
        "403"
    );
    assert_eq!(
        status(&raw(
            addr,
            format!("POST /?t={TOKEN} HTTP/1.1\r\nContent-Length: 3\r\n\r\nabc").as_bytes()
        )),
        "405"
    );
    assert_eq!(status(&raw(addr, b"garbage\r\n\r\n")), "400");
    let meta = raw(
        addr,
        format!("GET /api/meta?t={TOKEN} HTTP/1.1\r\n\r\n").as_bytes(),
    );
    assert_eq!(status(&meta), "200", "{meta}");
    assert!(meta.contains("\"kmax\":12"));
    stop.stop();
    th.join().unwrap();
}
