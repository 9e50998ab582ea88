//! What the server answers: the routes, their parameters and checks, step 1 per mesh and
//! feature (through the cache, kept in memory), and step 2 per request.
//!
//! Every route needs the token (`t`), else 403. Meshes are named by their index on the
//! command line, so nothing from a request reaches the file system. Every parameter is
//! checked (known names, K in 2..=Kmax, indices in range); a bad one is a 400 with one line.
//!
//! | route | parameters | answer |
//! | --- | --- | --- |
//! | `/` | | the page |
//! | `/viewer.js` | | the bundle |
//! | `/api/meta` | | JSON: meshes, Kmax, K, features, methods, clean-ups, fields, defaults |
//! | `/api/mesh` | mesh | u32 n, u32 m, f32 positions\[3n\], u32 triangles\[3m\] |
//! | `/api/step1` | mesh, feature | JSON: channel count per field, seconds |
//! | `/api/segment` | mesh, feature, method, cleanup, k | u32 L, JSON (L bytes), pad to 4, u16 label per triangle |
//! | `/api/field` | mesh, feature, field, channel | f32 per vertex |
//! | `/api/download` | mesh, feature, method, cleanup, k, format | `.seg`, PLY or VTP |

use crate::http::{Request, Response};
use artifact::{Artifact, Domain, Payload};
use pipeline::params::{Cleanup, Feature, KChoice, Method, Params};
use pipeline::stages::{self, MeshInput, Run, SdfValue, Stage};
use pipeline::Cache;
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

const PAGE: &str = include_str!("../web/index.html");
const BUNDLE: &[u8] = include_bytes!("../web/dist/viewer.js");

/// The K slider's maximum unless `--kmax` says otherwise.
pub const DEFAULT_KMAX: usize = 12;

/// The largest Kmax `--kmax` accepts (labels travel as u16; the palette repeats after 20).
pub const KMAX_LIMIT: usize = 64;

/// The fields the page can show as heat maps.
pub const FIELDS: [&str; 4] = ["f", "u", "sdf", "H"];

/// Everything the server needs, fixed at start-up.
pub struct Config {
    /// The meshes given on the command line, by index.
    pub meshes: Vec<MeshInput>,
    /// The parameters of the command line (the feature is the initial one).
    pub params: Params,
    /// The K slider's maximum.
    pub kmax: usize,
    /// The step-1 cache (a directory, normally).
    pub cache: Cache,
    /// The token every request must carry (hex).
    pub token: String,
}

/// Step 1 of one mesh under one feature, kept in memory.
struct Step1 {
    /// The (first) shape-function stage's artifact.
    feature: Artifact,
    /// The whole shape function f (both parts for spectral+sdf).
    f: Vec<Vec<f64>>,
    /// The raw per-vertex SDF, when the feature has it.
    sdf: Option<Vec<f64>>,
    u: Artifact,
}

/// The server's state.
pub struct App {
    cfg: Config,
    k0: usize,
    step1: Mutex<HashMap<(usize, u8), Arc<Step1>>>,
    extra: Mutex<HashMap<(usize, Stage), Arc<Artifact>>>,
    /// Held while a step-1 stage computes, so two requests never compute one twice.
    computing: Mutex<()>,
    /// Step-2 results by (mesh, feature, method, clean-up, K).
    memo: Mutex<HashMap<SegKey, Arc<Segmented>>>,
    /// Where to send (mesh, feature, method, clean-up, K) to compute the other Ks ahead.
    prefetch: Mutex<Option<std::sync::mpsc::Sender<SegKey>>>,
    /// The combinations whose other Ks were sent there.
    prefetched: Mutex<std::collections::HashSet<(usize, u8, u8, u8)>>,
}

/// (mesh, feature, method, clean-up, K) of a step-2 result.
type SegKey = (usize, u8, u8, u8, usize);

/// The most step-2 results kept in memory (each holds a label per vertex and per face).
const MEMO_LIMIT: usize = 512;

/// A refused or failed request: status and one line.
type Answer<T> = Result<T, (u16, String)>;

fn bad<T>(msg: impl Into<String>) -> Answer<T> {
    Err((400, msg.into()))
}

fn failed(e: pipeline::Error) -> (u16, String) {
    (500, e.to_string())
}

/// One step-2 result.
pub struct Segmented {
    /// The parameters in force (K set).
    pub params: Params,
    /// Per-vertex cluster labels.
    pub vertex_labels: Vec<u32>,
    /// Per-input-face labels (the `.seg`).
    pub face_labels: Vec<u32>,
    /// Per-triangle labels.
    pub tri_labels: Vec<u32>,
    /// Non-fatal warnings (a part count other than K).
    pub warnings: Vec<String>,
}

/// Constant-time comparison of the token.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

fn parse_enum<T: serde::de::DeserializeOwned>(what: &str, s: &str, known: &[&str]) -> Answer<T> {
    if !known.contains(&s) {
        return bad(format!(
            "unknown {what} '{s}' (known: {})",
            known.join(", ")
        ));
    }
    serde_json::from_value(serde_json::Value::String(s.into()))
        .map_err(|e| (400, format!("{what} '{s}': {e}")))
}

fn area(m: &mesh_io::Mesh, t: usize) -> f64 {
    let [a, b, c] = m.triangles[t].map(|i| m.vertices[i as usize]);
    let (u, v) = (
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
        [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
    );
    let x = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

fn f32_bytes(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter()
        .flat_map(|x| (x as f32).to_le_bytes())
        .collect()
}

/// A file-name-safe version of a mesh name.
fn safe_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl App {
    /// The state for `cfg` (nothing computed yet).
    ///
    /// # Errors
    /// [`pipeline::Error::Param`] for no mesh, a Kmax outside 2..=64, seeded clustering, `-k auto`,
    /// or parameters that fail [`Params::validate`].
    pub fn new(cfg: Config) -> pipeline::Result<App> {
        let param = |s: String| Err(pipeline::Error::Param(s));
        if cfg.meshes.is_empty() {
            return param("view needs at least one mesh".into());
        }
        if !(2..=KMAX_LIMIT).contains(&cfg.kmax) {
            return param(format!(
                "--kmax must be between 2 and {KMAX_LIMIT}, got {}",
                cfg.kmax
            ));
        }
        if cfg.params.method() == Method::Seeded {
            return param(
                "view offers kmeans and dp clustering; --method seeded needs `smcmr segment`"
                    .into(),
            );
        }
        if cfg.params.k == Some(KChoice::Auto) {
            return param(
                "view picks K on its slider; -k auto is for segment, cluster, run and psb \
                 (give -k N for the slider's first K)"
                    .into(),
            );
        }
        cfg.params.validate()?;
        let k0 = cfg
            .params
            .k
            .and_then(KChoice::fixed)
            .unwrap_or(pipeline::params::DEFAULT_K)
            .clamp(2, cfg.kmax);
        Ok(App {
            cfg,
            k0,
            step1: Mutex::default(),
            extra: Mutex::default(),
            computing: Mutex::new(()),
            memo: Mutex::default(),
            prefetch: Mutex::new(None),
            prefetched: Mutex::default(),
        })
    }

    /// Computes step 2 for every K of a combination ahead of the slider, on its own thread
    /// (one after the other, nearest K first), after the first request of that
    /// combination: K changes then answer from memory.
    pub fn start_prefetch(self: &Arc<Self>) {
        let (tx, rx) = std::sync::mpsc::channel::<SegKey>();
        if let Ok(mut p) = self.prefetch.lock() {
            *p = Some(tx);
        }
        let weak = Arc::downgrade(self);
        let _ = std::thread::Builder::new()
            .name("smcmr-view-prefetch".into())
            .spawn(move || {
                while let Ok((i, f, m, c, k0)) = rx.recv() {
                    let Some(app) = weak.upgrade() else { return };
                    let mut ks: Vec<usize> = (2..=app.cfg.kmax).filter(|&k| k != k0).collect();
                    ks.sort_by_key(|&k| k.abs_diff(k0));
                    for k in ks {
                        let _ = app.segment_memo((i, f, m, c, k));
                    }
                }
            });
    }

    fn from_key(key: SegKey) -> (Feature, Method, Cleanup) {
        let f = [Feature::Spectral, Feature::Sdf, Feature::SpectralSdf][usize::from(key.1)];
        let m = [Method::Kmeans, Method::Dp, Method::Seeded][usize::from(key.2)];
        let c = [Cleanup::None, Cleanup::Area, Cleanup::K][usize::from(key.3)];
        (f, m, c)
    }

    /// Step 2 from memory, else computed and remembered; with whether it was remembered.
    fn segment_memo(&self, key: SegKey) -> pipeline::Result<(Arc<Segmented>, bool)> {
        if let Some(s) = self.memo.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok((s, true));
        }
        let (f, m, c) = App::from_key(key);
        let s = Arc::new(self.segment(key.0, f, m, c, key.4)?);
        if let Ok(mut memo) = self.memo.lock() {
            if memo.len() >= MEMO_LIMIT {
                memo.clear();
            }
            memo.insert(key, s.clone());
        }
        Ok((s, false))
    }

    /// How many Ks of this combination are in memory.
    fn remembered(&self, key: SegKey) -> usize {
        self.memo.lock().map_or(0, |m| {
            (2..=self.cfg.kmax)
                .filter(|&k| m.contains_key(&(key.0, key.1, key.2, key.3, k)))
                .count()
        })
    }

    /// The token.
    pub fn token(&self) -> &str {
        &self.cfg.token
    }

    /// The meshes.
    pub fn meshes(&self) -> &[MeshInput] {
        &self.cfg.meshes
    }

    /// The cache (for its warnings and counts).
    pub fn cache(&self) -> &Cache {
        &self.cfg.cache
    }

    /// The parameters of `feature` (the command line's otherwise), with K = `k` and the
    /// method and clean-up given (else the command line's or the feature's default).
    fn params(&self, feature: Feature, k: usize, m: Option<Method>, c: Option<Cleanup>) -> Params {
        let base = Params {
            feature,
            ..self.cfg.params.clone()
        };
        Params {
            k: Some(KChoice::Fixed(k)),
            method: Some(m.unwrap_or(base.method())),
            cleanup: Some(c.unwrap_or(base.cleanup())),
            ..base
        }
    }

    /// Step 1 of mesh `i` under `feature`: from memory, else through the cache.
    ///
    /// # Errors
    /// The failing stage's error.
    pub fn step1(&self, i: usize, feature: Feature) -> pipeline::Result<(f64, bool)> {
        self.step1_arc(i, feature).map(|(_, s, fresh)| (s, fresh))
    }

    fn step1_arc(&self, i: usize, feature: Feature) -> pipeline::Result<(Arc<Step1>, f64, bool)> {
        let t = Instant::now();
        let key = (i, feature as u8);
        let have = |app: &App| app.step1.lock().ok().and_then(|m| m.get(&key).cloned());
        if let Some(s) = have(self) {
            return Ok((s, t.elapsed().as_secs_f64(), false));
        }
        let _g = self.computing.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = have(self) {
            return Ok((s, t.elapsed().as_secs_f64(), false));
        }
        let p = self.params(feature, self.k0, None, None);
        let mut run = Run::new(&self.cfg.cache, &self.cfg.meshes[i], &p, self.k0);
        run.get(Stage::Solve)?;
        let internal =
            || pipeline::Error::stage(&self.cfg.meshes[i].source, "view", "internal: no artifact");
        let sdf = match run.artifact(Stage::Sdf) {
            Some(a) => Some(
                stages::sdf_field(a, Domain::Vertex, SdfValue::Raw)?
                    .channel(0)
                    .to_vec(),
            ),
            None => None,
        };
        let s = Arc::new(Step1 {
            feature: run
                .artifact(Stage::of_feature(feature))
                .cloned()
                .ok_or_else(internal)?,
            f: stages::shape_function(&run, &p)?,
            sdf,
            u: run.artifact(Stage::Solve).cloned().ok_or_else(internal)?,
        });
        if let Ok(mut m) = self.step1.lock() {
            m.insert(key, s.clone());
        }
        Ok((s, t.elapsed().as_secs_f64(), true))
    }

    /// A shape-function stage of mesh `i` (curvature or SDF) for the heat maps.
    fn extra(&self, i: usize, stage: Stage) -> pipeline::Result<Arc<Artifact>> {
        let key = (i, stage);
        let have = |app: &App| app.extra.lock().ok().and_then(|m| m.get(&key).cloned());
        if let Some(a) = have(self) {
            return Ok(a);
        }
        let _g = self.computing.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(a) = have(self) {
            return Ok(a);
        }
        let mut run = Run::new(&self.cfg.cache, &self.cfg.meshes[i], &self.cfg.params, 2);
        let a = Arc::new(run.get(stage)?.clone());
        if let Ok(mut m) = self.extra.lock() {
            m.insert(key, a.clone());
        }
        Ok(a)
    }

    /// Step 2 of mesh `i`: clusters u* of `feature` into K parts with `method` and
    /// `cleanup`, through the same stages as `smcmr segment` (u* given, nothing cached).
    ///
    /// # Errors
    /// The clustering's error (too few distinct values, dp on several channels, ...).
    pub fn segment(
        &self,
        i: usize,
        feature: Feature,
        method: Method,
        cleanup: Cleanup,
        k: usize,
    ) -> pipeline::Result<Segmented> {
        let (s1, _, _) = self.step1_arc(i, feature)?;
        let p = self.params(feature, k, Some(method), Some(cleanup));
        p.validate()?;
        let input = &self.cfg.meshes[i];
        let memory = Cache::new(None)?;
        let mut run = Run::new(&memory, input, &p, k);
        let here = Path::new("(in memory)");
        run.give(Stage::of_feature(feature), s1.feature.clone(), here)?;
        run.give(Stage::Solve, s1.u.clone(), here)?;
        run.get(Stage::Labels)?;
        let warnings = stages::warnings(&run);
        let labels = |s: Stage| match run.artifact(s).map(|a| &a.payload) {
            Some(Payload::Labels(l)) => Ok(l.labels.clone()),
            _ => Err(pipeline::Error::stage(
                &input.source,
                "view",
                "internal: no labels",
            )),
        };
        let (vertex_labels, face_labels) = (labels(Stage::Cluster)?, labels(Stage::Labels)?);
        let tri_labels = input
            .mesh
            .source_face
            .iter()
            .map(|&f| face_labels[f as usize])
            .collect();
        Ok(Segmented {
            params: p,
            vertex_labels,
            face_labels,
            tri_labels,
            warnings,
        })
    }

    /// Answers one request. Never panics on any input (the server also catches panics).
    pub fn handle(&self, req: &Request) -> Response {
        let ok_token = req.query.get("t").is_some_and(|t| same(t, &self.cfg.token));
        if !ok_token {
            return Response::error(403, "missing or wrong token");
        }
        match self.route(req) {
            Ok(r) => r,
            Err((status, msg)) => Response::error(status, &msg),
        }
    }

    fn route(&self, req: &Request) -> Answer<Response> {
        let allowed: &[&str] = match req.path.as_str() {
            "/" | "/index.html" => &["flat"],
            "/viewer.js" | "/api/meta" => &[],
            "/api/mesh" => &["mesh"],
            "/api/step1" => &["mesh", "feature"],
            "/api/segment" => &["mesh", "feature", "method", "cleanup", "k"],
            "/api/field" => &["mesh", "feature", "field", "channel"],
            "/api/download" => &["mesh", "feature", "method", "cleanup", "k", "format"],
            _ => return Err((404, "no such page".into())),
        };
        let q = &req.query;
        if let Some(k) = q
            .keys()
            .find(|k| k.as_str() != "t" && !allowed.contains(&k.as_str()))
        {
            return bad(format!("unknown parameter '{k}' for {}", req.path));
        }
        let optional = ["flat"];
        if let Some(k) = allowed
            .iter()
            .find(|k| !optional.contains(k) && !q.contains_key(**k))
        {
            return bad(format!("missing parameter '{k}'"));
        }
        match req.path.as_str() {
            "/" | "/index.html" => Ok(Response::ok(
                "text/html; charset=utf-8",
                PAGE.replace("{{TOKEN}}", &self.cfg.token).into_bytes(),
            )),
            "/viewer.js" => Ok(Response::ok(
                "text/javascript; charset=utf-8",
                BUNDLE.to_vec(),
            )),
            "/api/meta" => Ok(self.meta()),
            "/api/mesh" => Ok(self.mesh_blob(self.mesh_index(q)?)),
            "/api/step1" => {
                let (i, f) = (self.mesh_index(q)?, self.feature(q)?);
                let (seconds, computed) = self.step1(i, f).map_err(failed)?;
                Ok(json_response(&json!({
                    "channels": self.channels(i, f)?,
                    "seconds": seconds,
                    "computed": computed,
                })))
            }
            "/api/segment" => {
                let t = Instant::now();
                let (s, hit, key) = self.segment_q(q)?;
                Ok(self.segment_blob(q, &s, t, hit, self.remembered(key)))
            }
            "/api/field" => self.field(q),
            _ => self.download(q),
        }
    }

    fn mesh_index(&self, q: &BTreeMap<String, String>) -> Answer<usize> {
        let s = &q["mesh"];
        let n = self.cfg.meshes.len();
        match s.parse::<usize>() {
            Ok(i) if i < n && !s.starts_with('+') => Ok(i),
            _ => bad(format!("mesh must be an index in 0..{n}, got '{s}'")),
        }
    }

    fn feature(&self, q: &BTreeMap<String, String>) -> Answer<Feature> {
        parse_enum(
            "feature",
            &q["feature"],
            &["spectral+sdf", "spectral", "sdf"],
        )
    }

    fn segment_q(&self, q: &BTreeMap<String, String>) -> Answer<(Arc<Segmented>, bool, SegKey)> {
        let i = self.mesh_index(q)?;
        let feature = self.feature(q)?;
        let method = parse_enum("method", &q["method"], &["kmeans", "dp"])?;
        let cleanup = parse_enum("cleanup", &q["cleanup"], &["none", "area", "k"])?;
        let ks = &q["k"];
        let kmax = self.cfg.kmax;
        let k = match ks.parse::<usize>() {
            Ok(k) if (2..=kmax).contains(&k) && !ks.starts_with('+') => k,
            _ => return bad(format!("k must be an integer in 2..={kmax}, got '{ks}'")),
        };
        // step 1 failing is the server's problem; step 2 failing is the parameters'
        self.step1(i, feature).map_err(failed)?;
        let (method, cleanup): (Method, Cleanup) = (method, cleanup);
        let key = (i, feature as u8, method as u8, cleanup as u8, k);
        let (s, hit) = self.segment_memo(key).map_err(|e| (400, e.to_string()))?;
        let combo = (key.0, key.1, key.2, key.3);
        let first = self.prefetched.lock().is_ok_and(|mut p| p.insert(combo));
        if first {
            if let Some(tx) = self.prefetch.lock().ok().and_then(|p| p.clone()) {
                let _ = tx.send(key);
            }
        }
        Ok((s, hit, key))
    }

    fn meta(&self) -> Response {
        let defaults: serde_json::Map<String, serde_json::Value> =
            [Feature::SpectralSdf, Feature::Spectral, Feature::Sdf]
                .into_iter()
                .map(|f| {
                    let p = self.params(f, self.k0, None, None);
                    let name = match f {
                        Feature::Spectral => "spectral",
                        Feature::Sdf => "sdf",
                        Feature::SpectralSdf => "spectral+sdf",
                    };
                    (
                        name.to_string(),
                        json!({ "method": p.method(), "cleanup": p.cleanup() }),
                    )
                })
                .collect();
        json_response(&json!({
            "meshes": self.cfg.meshes.iter().map(|m| json!({
                "name": m.name,
                "vertices": m.mesh.n_vertices(),
                "faces": m.mesh.n_input_faces,
                "triangles": m.mesh.n_triangles(),
            })).collect::<Vec<_>>(),
            "kmax": self.cfg.kmax,
            "k": self.k0,
            "feature": self.cfg.params.feature,
            "features": ["spectral+sdf", "spectral", "sdf"],
            "methods": ["kmeans", "dp"],
            "cleanups": ["none", "area", "k"],
            "fields": FIELDS,
            "defaults": defaults,
        }))
    }

    fn mesh_blob(&self, i: usize) -> Response {
        let m = &self.cfg.meshes[i].mesh;
        let mut b = Vec::with_capacity(8 + 12 * m.n_vertices() + 12 * m.n_triangles());
        b.extend((m.n_vertices() as u32).to_le_bytes());
        b.extend((m.n_triangles() as u32).to_le_bytes());
        b.extend(f32_bytes(m.vertices.iter().flatten().copied()));
        b.extend(m.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()));
        Response::ok("application/octet-stream", b)
    }

    /// Channel count per heat-map field of mesh `i` under `feature` (step 1 computed).
    fn channels(&self, i: usize, feature: Feature) -> Answer<serde_json::Value> {
        let (s1, _, _) = self.step1_arc(i, feature).map_err(failed)?;
        let u = match &s1.u.payload {
            Payload::Field(f) => f.d(),
            _ => 0,
        };
        let f = s1.f.len();
        Ok(json!({ "f": f, "u": u, "sdf": 1, "H": 1 }))
    }

    fn field(&self, q: &BTreeMap<String, String>) -> Answer<Response> {
        let (i, feature) = (self.mesh_index(q)?, self.feature(q)?);
        let name = q["field"].as_str();
        if !FIELDS.contains(&name) {
            return bad(format!(
                "unknown field '{name}' (known: {})",
                FIELDS.join(", ")
            ));
        }
        let values: Vec<Vec<f64>> = match name {
            "f" | "u" => {
                let (s1, _, _) = self.step1_arc(i, feature).map_err(failed)?;
                if name == "f" {
                    s1.f.clone()
                } else {
                    match &s1.u.payload {
                        Payload::Field(f) => f.channels(),
                        _ => Vec::new(),
                    }
                }
            }
            "sdf" => {
                let a = self.extra(i, Stage::Sdf).map_err(failed)?;
                let f = stages::sdf_field(&a, Domain::Vertex, SdfValue::Raw).map_err(failed)?;
                vec![f.channel(0).to_vec()]
            }
            _ => match &self.extra(i, Stage::Curvature).map_err(failed)?.payload {
                Payload::Field(f) => vec![f.channel(0).to_vec()],
                _ => Vec::new(),
            },
        };
        let cs = &q["channel"];
        let n = values.len();
        let c = match cs.parse::<usize>() {
            Ok(c) if c < n && !cs.starts_with('+') => c,
            _ => {
                return bad(format!(
                    "channel of {name} must be an index in 0..{n}, got '{cs}'"
                ))
            }
        };
        Ok(Response::ok(
            "application/octet-stream",
            f32_bytes(values[c].iter().copied()),
        ))
    }

    fn segment_blob(
        &self,
        q: &BTreeMap<String, String>,
        s: &Segmented,
        t: Instant,
        remembered: bool,
        ks_in_memory: usize,
    ) -> Response {
        let i = self.mesh_index(q).unwrap_or(0);
        let m = &self.cfg.meshes[i].mesh;
        let nparts = s.tri_labels.iter().max().map_or(1, |&x| x as usize + 1);
        let pal = preview::palette(nparts);
        let mut faces = vec![0usize; nparts];
        for &l in &s.face_labels {
            faces[l as usize] += 1;
        }
        let mut areas = vec![0f64; nparts];
        for (t, &l) in s.tri_labels.iter().enumerate() {
            areas[l as usize] += area(m, t);
        }
        let total: f64 = areas.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        let legend: Vec<_> = (0..nparts)
            .filter(|&l| faces[l] > 0)
            .map(|l| {
                json!({ "label": l, "color": pal[l], "faces": faces[l], "area": areas[l] / total })
            })
            .collect();
        let mut j = serde_json::to_vec(&json!({
            "parts": legend.len(),
            "k": s.params.k,
            "legend": legend,
            "warnings": s.warnings,
            "server_ms": t.elapsed().as_secs_f64() * 1e3,
            "from_memory": remembered,
            "ks_in_memory": ks_in_memory,
        }))
        .unwrap_or_default();
        let len = j.len() as u32;
        while j.len() & 3 != 0 {
            j.push(b' ');
        }
        let mut b = Vec::with_capacity(4 + j.len() + 2 * s.tri_labels.len());
        b.extend(len.to_le_bytes());
        b.extend(j);
        b.extend(
            s.tri_labels
                .iter()
                .flat_map(|&l| u16::try_from(l).unwrap_or(u16::MAX).to_le_bytes()),
        );
        Response::ok("application/octet-stream", b)
    }

    fn download(&self, q: &BTreeMap<String, String>) -> Answer<Response> {
        let format = q["format"].as_str();
        if !["seg", "ply", "vtp"].contains(&format) {
            return bad(format!("unknown format '{format}' (known: seg, ply, vtp)"));
        }
        let (s, _, _) = self.segment_q(q)?;
        let i = self.mesh_index(q)?;
        let input = &self.cfg.meshes[i];
        let nparts = s.tri_labels.iter().max().map_or(1, |&x| x as usize + 1);
        let pal = preview::palette(nparts);
        let (body, ctype) = match format {
            "seg" => (
                mesh_io::seg::to_string(&s.face_labels).into_bytes(),
                "text/plain; charset=utf-8",
            ),
            "ply" => (
                mesh_io::ply::to_bytes_labelled(
                    &input.mesh,
                    Some(&s.vertex_labels),
                    &s.tri_labels,
                    &pal,
                    mesh_io::ply::Encoding::Ascii,
                )
                .map_err(|e| (500, e.to_string()))?,
                "application/octet-stream",
            ),
            _ => (self.vtp(i, &s)?, "application/octet-stream"),
        };
        let name = format!("{}.k{}.{format}", safe_name(&input.name), q["k"]);
        let mut r = Response::ok(ctype, body);
        r.headers.push((
            "Content-Disposition",
            format!("attachment; filename=\"{name}\""),
        ));
        Ok(r)
    }

    /// The VTP of what is shown: f, u*, H (spectral) or the raw SDF, labels on points and
    /// cells, as `smcmr segment` writes it.
    fn vtp(&self, i: usize, s: &Segmented) -> Answer<Vec<u8>> {
        let feature = s.params.feature;
        let (s1, _, _) = self.step1_arc(i, feature).map_err(failed)?;
        let Payload::Field(u) = &s1.u.payload else {
            return Err((500, "internal: u payload".into()));
        };
        let h = match feature {
            Feature::Spectral | Feature::SpectralSdf => {
                Some(self.extra(i, Stage::Curvature).map_err(failed)?)
            }
            Feature::Sdf => None,
        };
        let h = match h.as_deref().map(|a| &a.payload) {
            Some(Payload::Field(h)) => Some(h.channel(0)),
            _ => None,
        };
        let arrays = pipeline::segment::VtkArrays {
            f: &s1.f,
            u,
            h,
            sdf: s1.sdf.as_deref(),
            vertex_labels: &s.vertex_labels,
            tri_labels: &s.tri_labels,
        };
        pipeline::segment::vtk_files(&self.cfg.meshes[i].mesh, &arrays)
            .map(|(vtp, _)| vtp)
            .map_err(|e| (500, e.to_string()))
    }
}

fn json_response(v: &serde_json::Value) -> Response {
    Response::ok(
        "application/json",
        serde_json::to_vec(v).unwrap_or_default(),
    )
}
