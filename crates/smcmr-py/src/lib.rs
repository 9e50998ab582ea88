//! `smcmr._smcmr`: the Rust half of the Python package `smcmr` (the Python half, in
//! `python/smcmr/__init__.py`, adds keyword defaults, the `Segmentation` class and
//! docstrings). Every function converts numpy arrays to the pipeline's types, runs the
//! pipeline with the GIL released, and turns every failure into a `ValueError` carrying
//! the pipeline's one-line message; a panic inside the computation is caught and also
//! reported as a `ValueError` instead of unwinding into the interpreter.

use artifact::{Artifact, Domain, Payload};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pipeline::params::{Feature, Params};
use pipeline::stages::{self, MeshInput, Run, SdfValue, Stage};
use pipeline::Cache;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// A new 1-D float64 array.
type F64Array1<'py> = Bound<'py, PyArray1<f64>>;
/// A new 2-D float64 array.
type F64Array2<'py> = Bound<'py, PyArray2<f64>>;

/// What messages name a mesh given as arrays by.
const SOURCE: &str = "<arrays>";

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `f` without the GIL; a pipeline error or a panic becomes a `ValueError`.
fn compute<T: Send, E: std::fmt::Display + Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, E> + Send,
) -> PyResult<T> {
    let r = py.detach(|| {
        catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            format!("internal error (please report): {what}")
        })
    });
    match r {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(value_error(e)),
        Err(msg) => Err(value_error(msg)),
    }
}

/// `shape (a, b) and dtype X` of any object, for error messages.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    match obj.cast::<PyUntypedArray>() {
        Ok(a) => {
            let shape: Vec<String> = a.shape().iter().map(|s| s.to_string()).collect();
            let shape = if shape.len() == 1 {
                format!("({},)", shape[0])
            } else {
                format!("({})", shape.join(", "))
            };
            format!("shape {shape} and dtype {}", a.dtype())
        }
        Err(_) => format!(
            "a {} (not a numpy array)",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ),
    }
}

/// A float32/float64 array of 1 or 2 dimensions as rows of `f64`. `cols` = `Some(c)`
/// demands exactly `c` columns (2-D); `None` accepts `(n,)` (one column) and `(n, d)`.
fn float_rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    want: &str,
    cols: Option<usize>,
) -> PyResult<(usize, usize, Vec<f64>)> {
    let bad = || {
        value_error(format!(
            "{name} must be {want} array of float32 or float64, got {}",
            describe(obj)
        ))
    };
    let (n, d, data) = if let Ok(a) = obj.cast::<PyArray2<f64>>() {
        let r = a.readonly();
        let v = r.as_array();
        (
            v.nrows(),
            v.ncols(),
            v.iter().copied().collect::<Vec<f64>>(),
        )
    } else if let Ok(a) = obj.cast::<PyArray2<f32>>() {
        let r = a.readonly();
        let v = r.as_array();
        (v.nrows(), v.ncols(), v.iter().map(|&x| x as f64).collect())
    } else if let (None, Ok(a)) = (cols, obj.cast::<PyArray1<f64>>()) {
        let r = a.readonly();
        let v = r.as_array();
        (v.len(), 1, v.iter().copied().collect())
    } else if let (None, Ok(a)) = (cols, obj.cast::<PyArray1<f32>>()) {
        let r = a.readonly();
        let v = r.as_array();
        (v.len(), 1, v.iter().map(|&x| x as f64).collect())
    } else {
        return Err(bad());
    };
    if cols.is_some_and(|c| c != d) || d == 0 {
        return Err(bad());
    }
    if let Some(i) = data.iter().position(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "{name}: row {} has a non-finite value ({})",
            i / d,
            data[i]
        )));
    }
    Ok((n, d, data))
}

/// An int32/int64 array of shape `(m, 3)` (`cols` = 3) or `(m,)` (`cols` = 1) as `u32`,
/// refusing negative values and values `>= bound`.
fn index_rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    want: &str,
    cols: usize,
    bound: Option<(usize, &str)>,
) -> PyResult<Vec<u32>> {
    let bad = || {
        value_error(format!(
            "{name} must be {want} array of int32 or int64, got {}",
            describe(obj)
        ))
    };
    let (d, data): (usize, Vec<i64>) = if cols == 1 {
        if let Ok(a) = obj.cast::<PyArray1<i64>>() {
            (1, a.readonly().as_array().iter().copied().collect())
        } else if let Ok(a) = obj.cast::<PyArray1<i32>>() {
            (
                1,
                a.readonly().as_array().iter().map(|&x| x as i64).collect(),
            )
        } else {
            return Err(bad());
        }
    } else if let Ok(a) = obj.cast::<PyArray2<i64>>() {
        let r = a.readonly();
        let v = r.as_array();
        (v.ncols(), v.iter().copied().collect())
    } else if let Ok(a) = obj.cast::<PyArray2<i32>>() {
        let r = a.readonly();
        let v = r.as_array();
        (v.ncols(), v.iter().map(|&x| x as i64).collect())
    } else {
        return Err(bad());
    };
    if d != cols {
        return Err(bad());
    }
    let limit = bound.map_or(u32::MAX as i64, |(b, _)| (b as i64).min(u32::MAX as i64));
    let mut out = Vec::with_capacity(data.len());
    for (i, &x) in data.iter().enumerate() {
        if x < 0 || x >= limit {
            let at = if cols == 1 {
                format!("{name}[{i}]")
            } else {
                format!("{name}[{}, {}]", i / cols, i % cols)
            };
            let why = if x < 0 {
                "is negative".to_string()
            } else {
                match bound {
                    Some((b, what)) => format!("is out of range: {what} has {b}"),
                    None => "is out of range".to_string(),
                }
            };
            return Err(value_error(format!("{at} = {x} {why}")));
        }
        out.push(x as u32);
    }
    Ok(out)
}

/// A mesh from numpy `V` (n x 3 float) and `F` (m x 3 int).
fn mesh_from(v: &Bound<'_, PyAny>, f: &Bound<'_, PyAny>) -> PyResult<MeshInput> {
    let (n, _, coords) = float_rows(v, "V", "an (n, 3)", Some(3))?;
    let idx = index_rows(f, "F", "an (m, 3)", 3, Some((n, "V's vertex count")))?;
    let vertices: Vec<[f64; 3]> = coords.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let triangles: Vec<[u32; 3]> = idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mesh = mesh_io::Mesh::from_triangles(vertices, triangles).map_err(value_error)?;
    Ok(MeshInput::new("mesh", SOURCE, mesh))
}

/// A Python value (dict/list/str/int/float/bool/None, numpy scalars) as JSON.
fn to_json(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<serde_json::Value> {
    use serde_json::Value;
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>()
        || obj.hasattr("__index__")? && !obj.is_instance_of::<PyFloat>()
    {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
    }
    if obj.is_instance_of::<PyFloat>()
        || obj.hasattr("__float__")? && !obj.is_instance_of::<PyString>()
    {
        if let Ok(x) = obj.extract::<f64>() {
            return serde_json::Number::from_f64(x)
                .map(Value::Number)
                .ok_or_else(|| value_error(format!("{name} must be a finite number, got {x}")));
        }
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| value_error(format!("{name}: parameter names must be strings")))?;
            let v = to_json(&v, &k)?;
            m.insert(k, v);
        }
        return Ok(Value::Object(m));
    }
    if obj.is_instance_of::<PyList>()
        || obj.is_instance_of::<PyTuple>()
        || obj.cast::<PyUntypedArray>().is_ok()
    {
        let mut out = Vec::new();
        for x in obj.try_iter()? {
            out.push(to_json(&x?, name)?);
        }
        return Ok(Value::Array(out));
    }
    Err(value_error(format!(
        "{name}: cannot use a value of type {}",
        obj.get_type().name()?
    )))
}

/// `Params` from a dict of keyword arguments (names as in manifests: `p`, `alpha`,
/// `boundary_sigma`, ...): an unknown name or a wrong type is an error naming it.
fn params_from(kw: Option<&Bound<'_, PyDict>>) -> PyResult<(Params, Vec<String>)> {
    let Some(kw) = kw else {
        return Ok((Params::default(), Vec::new()));
    };
    let v = to_json(kw.as_any(), "params")?;
    let names: Vec<String> = v
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    let p: Params =
        serde_json::from_value(v).map_err(|e| value_error(format!("parameters: {e}")))?;
    p.validate().map_err(value_error)?;
    Ok((p, names))
}

/// The cache: a directory shared with the CLI's `--cache`, or none.
fn cache_from(dir: Option<PathBuf>) -> PyResult<Cache> {
    match dir {
        Some(d) => Cache::new(Some(&d)).map_err(value_error),
        None => Ok(Cache::default()),
    }
}

fn cache_warnings(c: &Cache) -> Vec<String> {
    c.warnings.lock().map(|w| w.clone()).unwrap_or_default()
}

/// n x d array from d channels of n values.
fn channels_to_array<'py>(py: Python<'py>, n: usize, ch: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let d = ch.len();
    let mut a = Array2::<f64>::zeros((n, d));
    for (c, col) in ch.iter().enumerate() {
        for (i, &x) in col.iter().enumerate().take(n) {
            a[[i, c]] = x;
        }
    }
    a.into_pyarray(py)
}

fn labels_to_array<'py>(py: Python<'py>, l: &[u32]) -> Bound<'py, PyArray1<i64>> {
    l.iter()
        .map(|&x| x as i64)
        .collect::<Vec<i64>>()
        .into_pyarray(py)
}

/// A JSON value as the Python object `json.loads` would give.
fn from_json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64(), n.as_f64()) {
            (Some(i), _, _) => i.into_pyobject(py)?.into_any(),
            (_, Some(u), _) => u.into_pyobject(py)?.into_any(),
            (_, _, Some(x)) => x.into_pyobject(py)?.into_any(),
            _ => py.None().into_bound(py),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(from_json(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, from_json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Whole segmentation. Returns a dict with face_labels, vertex_labels, f, u, timings,
/// params, warnings, solver_log, k and k_auto (how K was chosen with `k="auto"`, else
/// None). `k` is a number of parts or `"auto"`.
#[pyfunction]
#[pyo3(signature = (v, f, k=None, params=None, cache=None))]
#[pyo3(name = "segment")]
fn py_segment<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    k: Option<&Bound<'py, PyAny>>,
    params: Option<&Bound<'py, PyDict>>,
    cache: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let input = mesh_from(v, f)?;
    let (mut p, _) = params_from(params)?;
    if let Some(k) = k {
        p.k = Some(if k.extract::<String>().ok().as_deref() == Some("auto") {
            pipeline::params::KChoice::Auto
        } else {
            let k: i64 = k
                .extract()
                .map_err(|_| value_error("k must be an integer or \"auto\""))?;
            if k < 1 {
                return Err(value_error(format!(
                    "-k must be between 1 and 1000, got {k}"
                )));
            }
            pipeline::params::KChoice::Fixed(k as usize)
        });
        p.validate().map_err(value_error)?;
    }
    let cache = cache_from(cache)?;
    let n = input.mesh.n_vertices();
    let s = compute(py, || {
        pipeline::segment::segment(input, &p, None, None, &cache, None)
    })?;
    let u = match &s.u.payload {
        Payload::Field(fl) => fl.channels(),
        other => {
            return Err(value_error(format!(
                "internal: u* is a {} artifact",
                other.kind()
            )))
        }
    };
    let out = PyDict::new(py);
    out.set_item("face_labels", labels_to_array(py, &s.face_labels))?;
    out.set_item("vertex_labels", labels_to_array(py, &s.vertex_labels))?;
    out.set_item("f", channels_to_array(py, n, &s.f))?;
    out.set_item("u", channels_to_array(py, n, &u))?;
    let h = match s.h.as_ref().map(|a| &a.payload) {
        Some(Payload::Field(h)) => Some(h.channel(0).to_vec().into_pyarray(py)),
        _ => None,
    };
    out.set_item("h", h)?;
    let timings = PyDict::new(py);
    for t in &s.timings {
        let prev: f64 = match timings.get_item(&t.stage)? {
            Some(x) => x.extract()?,
            None => 0.0,
        };
        timings.set_item(&t.stage, prev + t.seconds)?;
    }
    out.set_item("timings", timings)?;
    let pv = serde_json::to_value(&s.params).map_err(value_error)?;
    out.set_item("params", from_json(py, &pv)?)?;
    let mut warnings = s.warnings.clone();
    warnings.extend(cache_warnings(&cache));
    out.set_item("warnings", warnings)?;
    let log = serde_json::to_value(s.solver_log()).map_err(value_error)?;
    out.set_item("solver_log", from_json(py, &log)?)?;
    out.set_item("k", s.k)?;
    let ka = serde_json::to_value(&s.k_auto).map_err(value_error)?;
    out.set_item("k_auto", from_json(py, &ka)?)?;
    Ok(out)
}

/// Runs the graph up to `stage` on arrays, through the cache; the artifact's payload.
fn run_stage(
    py: Python<'_>,
    input: &MeshInput,
    p: &Params,
    stage: Stage,
    cache: &Cache,
) -> PyResult<(Artifact, Vec<String>)> {
    compute(py, || {
        let mut run = Run::new(cache, input, p, pipeline::params::DEFAULT_K);
        let payload = run.get(stage)?.clone();
        let mut w = stages::warnings(&run);
        w.extend(cache_warnings(cache));
        Ok::<_, pipeline::Error>((payload, w))
    })
}

/// Mean curvature H per vertex.
#[pyfunction]
#[pyo3(signature = (v, f, cache=None))]
#[pyo3(name = "curvature")]
fn py_curvature<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    cache: Option<PathBuf>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let input = mesh_from(v, f)?;
    let cache = cache_from(cache)?;
    let (a, _) = run_stage(py, &input, &Params::default(), Stage::Curvature, &cache)?;
    match a.payload {
        Payload::Field(h) => Ok(h.channel(0).to_vec().into_pyarray(py)),
        other => Err(value_error(format!(
            "internal: curvature is a {} artifact",
            other.kind()
        ))),
    }
}

/// Smallest non-trivial eigenpairs of the affinity Laplacian: (values, vectors, warnings).
#[pyfunction]
#[pyo3(signature = (v, f, k=8, affinity_sigma=0.5, cache=None))]
#[pyo3(name = "spectra")]
fn py_spectra<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    k: i64,
    affinity_sigma: f64,
    cache: Option<PathBuf>,
) -> PyResult<(F64Array1<'py>, F64Array2<'py>, Vec<String>)> {
    let input = mesh_from(v, f)?;
    if !(1..=200).contains(&k) {
        return Err(value_error(format!(
            "--eigs must be between 1 and 200, got {k}"
        )));
    }
    let p = Params {
        eigs: Some(k as usize),
        affinity_sigma,
        ..Params::default()
    };
    p.validate().map_err(value_error)?;
    let cache = cache_from(cache)?;
    let (a, w) = run_stage(py, &input, &p, Stage::Spectra, &cache)?;
    match a.payload {
        Payload::Eigen(e) => Ok((
            e.values.into_pyarray(py),
            channels_to_array(py, input.mesh.n_vertices(), &e.vectors),
            w,
        )),
        other => Err(value_error(format!(
            "internal: spectra is a {} artifact",
            other.kind()
        ))),
    }
}

/// The sdf mode's ray count (the default of `sdf()`, which computes the field alone).
fn sdf_default_rays() -> usize {
    Params {
        feature: Feature::Sdf,
        ..Params::default()
    }
    .rays()
}

/// Shape diameter function: (per_vertex, per_face, warnings).
#[pyfunction]
#[pyo3(signature = (v, f, rays=sdf_default_rays() as i64, cone=Params::default().cone, normalized=true, cache=None))]
#[pyo3(name = "sdf")]
fn py_sdf<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    rays: i64,
    cone: f64,
    normalized: bool,
    cache: Option<PathBuf>,
) -> PyResult<(F64Array1<'py>, F64Array1<'py>, Vec<String>)> {
    let input = mesh_from(v, f)?;
    if !(1..=10_000).contains(&rays) {
        return Err(value_error(format!(
            "--rays must be between 1 and 10000, got {rays}"
        )));
    }
    let p = Params {
        feature: Feature::Sdf,
        rays: Some(rays as usize),
        cone,
        ..Params::default()
    };
    p.validate().map_err(value_error)?;
    let cache = cache_from(cache)?;
    let value = if normalized {
        SdfValue::Normalized
    } else {
        SdfValue::Raw
    };
    // the per-vertex (stage sdf) and per-face (stage sdf_faces) fields
    let (pv, wv) = run_stage(py, &input, &p, Stage::Sdf, &cache)?;
    let (pf, wf) = run_stage(py, &input, &p, Stage::SdfFaces, &cache)?;
    let pick = |a: &Artifact, domain: Domain| -> PyResult<Vec<f64>> {
        Ok(stages::sdf_field(a, domain, value)
            .map_err(value_error)?
            .channel(0)
            .to_vec())
    };
    let (pv, pf) = (pick(&pv, Domain::Vertex)?, pick(&pf, Domain::Face)?);
    let mut w = wv;
    w.extend(wf.into_iter().filter(|x| x.contains("faces")));
    Ok((pv.into_pyarray(py), pf.into_pyarray(py), w))
}

/// Step 1 on a given shape function f (n x d or n): u* (n x d) and the solver log.
#[pyfunction]
#[pyo3(signature = (v, f, field, params=None))]
#[pyo3(name = "solve")]
fn py_solve<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    field: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyAny>)> {
    let input = mesh_from(v, f)?;
    let n = input.mesh.n_vertices();
    let (rows, d, data) = float_rows(field, "f", "an (n, d) or (n,)", None)?;
    if rows != n {
        return Err(value_error(format!(
            "f has {rows} rows, but V has {n} vertices"
        )));
    }
    let (mut p, names) = params_from(params)?;
    // f is any array: without `feature`, the spectral mode's solve defaults (alpha 10,
    // 3 outer iterations), as `smcmr solve --spectra` implies that mode
    if !names.iter().any(|n| n == "feature") {
        p.feature = pipeline::params::Feature::Spectral;
    }
    for name in &names {
        if name == "d" {
            return Err(value_error(
                "d has no effect here: the channels of solve are the columns of f",
            ));
        }
    }
    let names: Vec<&str> = names
        .iter()
        .map(String::as_str)
        .filter(|n| *n != "feature")
        .collect();
    stages::check_applicable(&names, &[Stage::Solve], &p, keyword).map_err(value_error)?;
    let channels: Vec<Vec<f64>> = (0..d)
        .map(|c| (0..rows).map(|i| data[i * d + c]).collect())
        .collect();
    let sol = compute(py, || {
        let graph = mesh_io::VertexGraph::new(&input.mesh);
        let bf =
            (p.beta > 0.0).then(|| stages::beta_factor(&::curvature::mean_curvature(&input.mesh)));
        smcmr_solve::solve(&graph, &channels, &p.solve_params(), bf.as_deref())
            .map_err(|e| pipeline::Error::stage(SOURCE, "solve", e))
    })?;
    let log = serde_json::to_value(&sol.log).map_err(value_error)?;
    Ok((channels_to_array(py, n, &sol.u), from_json(py, &log)?))
}

/// A parameter as Python spells it: the keyword itself.
fn keyword(name: &str) -> String {
    name.to_string()
}

/// Step 2 on u (n x d or n): per-vertex labels.
#[pyfunction]
#[pyo3(signature = (u, k, method, restarts=4, seed=1, seeds=None))]
#[pyo3(name = "cluster")]
fn py_cluster<'py>(
    py: Python<'py>,
    u: &Bound<'py, PyAny>,
    k: Option<i64>,
    method: &str,
    restarts: i64,
    seed: u64,
    seeds: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let (n, d, data) = float_rows(u, "u", "an (n, d) or (n,)", None)?;
    let channels: Vec<Vec<f64>> = (0..d)
        .map(|c| (0..n).map(|i| data[i * d + c]).collect())
        .collect();
    let need_k = || -> PyResult<usize> {
        match k {
            Some(k) if (1..=1000).contains(&k) => Ok(k as usize),
            Some(k) => Err(value_error(format!(
                "k must be between 1 and 1000, got {k}"
            ))),
            None => Err(value_error(format!("k is needed by method {method:?}"))),
        }
    };
    let c = match method {
        "kmeans" => {
            let k = need_k()?;
            if !(1..=1_000_000).contains(&restarts) {
                return Err(value_error(format!(
                    "restarts must be between 1 and 1000000, got {restarts}"
                )));
            }
            if seeds.is_some() {
                return Err(value_error(
                    "seeds has no effect here: it is read by method \"seeded\" only",
                ));
            }
            compute(py, || {
                ::cluster::kmeans(&channels, k, restarts as usize, seed)
            })?
        }
        "dp" => {
            let k = need_k()?;
            if d != 1 {
                return Err(value_error(format!(
                    "method \"dp\" clusters one channel: u has {d} columns"
                )));
            }
            compute(py, || ::cluster::optimal_1d(&channels[0], k))?
        }
        "seeded" => {
            let Some(s) = seeds else {
                return Err(value_error(
                    "method \"seeded\" needs seeds=[v1, v2, ...] (one vertex per part)",
                ));
            };
            let seeds = seed_list(s, n)?;
            if let Some(k) = k {
                if k < 0 || k as usize != seeds.len() {
                    return Err(value_error(format!(
                        "method \"seeded\" makes one part per seed: {} seeds given, but k = {k}",
                        seeds.len()
                    )));
                }
            }
            compute(py, || ::cluster::seeded(&channels, &seeds))?
        }
        m => {
            return Err(value_error(format!(
                "method must be \"kmeans\", \"dp\" or \"seeded\", got {m:?}"
            )))
        }
    };
    Ok(labels_to_array(py, &c.labels))
}

/// Seed vertices from a list or int array, each in `0..n`.
fn seed_list(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<usize>> {
    let mut out = Vec::new();
    for (i, x) in obj.try_iter()?.enumerate() {
        let x = x?;
        let v: i64 = x.extract().map_err(|_| {
            value_error(format!(
                "seeds[{i}] must be an integer vertex index, got {}",
                describe(&x)
            ))
        })?;
        if v < 0 || v as usize >= n {
            return Err(value_error(format!(
                "seeds[{i}] = {v} is out of range: u has {n} rows"
            )));
        }
        out.push(v as usize);
    }
    Ok(out)
}

/// Reads a mesh file: (V (n, 3) float64, F (m, 3) int64), triangulated.
#[pyfunction]
#[pyo3(name = "read_mesh")]
fn py_read_mesh<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(F64Array2<'py>, Bound<'py, PyArray2<i64>>)> {
    let m = compute(py, || mesh_io::read(&path))?;
    let n = m.n_vertices();
    let v = Array2::from_shape_vec((n, 3), m.vertices.iter().flatten().copied().collect())
        .map_err(value_error)?;
    let f = Array2::from_shape_vec(
        (m.n_triangles(), 3),
        m.triangles.iter().flatten().map(|&i| i as i64).collect(),
    )
    .map_err(value_error)?;
    Ok((v.into_pyarray(py), f.into_pyarray(py)))
}

/// Benchmark scores of `labels` (one per face) against human segmentations.
#[pyfunction]
#[pyo3(name = "evaluate")]
fn py_evaluate<'py>(
    py: Python<'py>,
    labels: &Bound<'py, PyAny>,
    human_labels: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let input = mesh_from(v, f)?;
    let seg = index_rows(labels, "labels", "an (m,)", 1, None)?;
    let mut humans = Vec::new();
    for (i, h) in human_labels.try_iter()?.enumerate() {
        humans.push(index_rows(
            &h?,
            &format!("human_labels[{i}]"),
            "an (m,)",
            1,
            None,
        )?);
    }
    let s = compute(py, || ::evaluate::evaluate(&input.mesh, &seg, &humans))?;
    let out = PyDict::new(py);
    for (k, x) in [
        ("1-RI", s.ri_error),
        ("HD", s.hd),
        ("Rm", s.rm),
        ("Rf", s.rf),
        ("GCE", s.gce),
        ("LCE", s.lce),
        ("CD", s.cd),
    ] {
        out.set_item(k, x)?;
    }
    Ok(out)
}

/// The compiled half of `smcmr`.
#[pymodule]
fn _smcmr(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(py_segment, m)?)?;
    m.add_function(wrap_pyfunction!(py_curvature, m)?)?;
    m.add_function(wrap_pyfunction!(py_spectra, m)?)?;
    m.add_function(wrap_pyfunction!(py_sdf, m)?)?;
    m.add_function(wrap_pyfunction!(py_solve, m)?)?;
    m.add_function(wrap_pyfunction!(py_cluster, m)?)?;
    m.add_function(wrap_pyfunction!(py_read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(py_evaluate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
