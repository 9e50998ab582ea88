//! Shaded, multi-view PNG previews of a mesh with one colour per part, so a person sees a
//! segmentation without opening a viewer.
//!
//! A small z-buffered software rasteriser: orthographic views from four directions
//! (front, right, back, top) in a 2 x 2 grid, Lambert shading with a head light plus
//! ambient, back faces shaded too (meshes may be open or inconsistently oriented).

use mesh_io::Mesh;

/// A qualitative palette (Tableau 20 order, then a golden-angle hue walk) of `n` colours.
pub fn palette(n: usize) -> Vec<[u8; 3]> {
    const BASE: [[u8; 3]; 20] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
        [174, 199, 232],
        [255, 187, 120],
        [152, 223, 138],
        [255, 152, 150],
        [197, 176, 213],
        [196, 156, 148],
        [247, 182, 210],
        [199, 199, 199],
        [219, 219, 141],
        [158, 218, 229],
    ];
    (0..n)
        .map(|i| {
            if i < BASE.len() {
                BASE[i]
            } else {
                let h = (i as f64 * 137.508).rem_euclid(360.0) / 60.0;
                let x = 1.0 - (h % 2.0 - 1.0).abs();
                let (r, g, b) = match h as u32 {
                    0 => (1.0, x, 0.0),
                    1 => (x, 1.0, 0.0),
                    2 => (0.0, 1.0, x),
                    3 => (0.0, x, 1.0),
                    4 => (x, 0.0, 1.0),
                    _ => (1.0, 0.0, x),
                };
                [
                    (r * 200.0 + 40.0) as u8,
                    (g * 200.0 + 40.0) as u8,
                    (b * 200.0 + 40.0) as u8,
                ]
            }
        })
        .collect()
}

/// Renders the mesh with per-triangle colours into an RGB image of `2*size x 2*size`
/// pixels (four `size x size` views). Returns row-major RGB bytes.
///
/// # Panics
/// Never; `face_rgb` shorter than the triangle count falls back to grey for the rest.
pub fn render(mesh: &Mesh, face_rgb: &[[u8; 3]], size: usize) -> Vec<u8> {
    let w = 2 * size;
    let mut img = vec![255u8; w * w * 3];
    let (lo, hi) = mesh_io::geometry::bounding_box(mesh).unwrap_or(([0.0; 3], [1.0; 3]));
    let c = [
        (lo[0] + hi[0]) / 2.0,
        (lo[1] + hi[1]) / 2.0,
        (lo[2] + hi[2]) / 2.0,
    ];
    let radius = mesh
        .vertices
        .iter()
        .map(|v| ((v[0] - c[0]).powi(2) + (v[1] - c[1]).powi(2) + (v[2] - c[2]).powi(2)).sqrt())
        .fold(1e-12, f64::max);
    // view bases: (right, up, towards viewer)
    let views: [([f64; 3], [f64; 3], [f64; 3]); 4] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
        ([-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
    ];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let normals = mesh_io::face_normals(mesh);
    let scale = 0.48 * size as f64 / radius;
    let mut zbuf = vec![f64::NEG_INFINITY; size * size];
    for (vi, (r, u, f)) in views.iter().enumerate() {
        zbuf.iter_mut().for_each(|z| *z = f64::NEG_INFINITY);
        let (ox, oy) = ((vi % 2) * size, (vi / 2) * size);
        let proj: Vec<[f64; 3]> = mesh
            .vertices
            .iter()
            .map(|p| {
                let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
                [
                    size as f64 / 2.0 + dot(d, *r) * scale,
                    size as f64 / 2.0 - dot(d, *u) * scale,
                    dot(d, *f),
                ]
            })
            .collect();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let [a, b, cc] = tri.map(|i| proj[i as usize]);
            let shade = 0.25 + 0.75 * dot(normals[t], *f).abs();
            let col = face_rgb
                .get(t)
                .copied()
                .unwrap_or([160, 160, 160])
                .map(|x| (x as f64 * shade).min(255.0) as u8);
            let area = (b[0] - a[0]) * (cc[1] - a[1]) - (b[1] - a[1]) * (cc[0] - a[0]);
            if area.abs() < 1e-12 {
                continue;
            }
            let minx = a[0].min(b[0]).min(cc[0]).floor().max(0.0) as usize;
            let maxx = (a[0].max(b[0]).max(cc[0]).ceil() as isize).min(size as isize - 1);
            let miny = a[1].min(b[1]).min(cc[1]).floor().max(0.0) as usize;
            let maxy = (a[1].max(b[1]).max(cc[1]).ceil() as isize).min(size as isize - 1);
            if maxx < 0 || maxy < 0 {
                continue;
            }
            for y in miny..=maxy as usize {
                for x in minx..=maxx as usize {
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let w0 = ((b[0] - px) * (cc[1] - py) - (b[1] - py) * (cc[0] - px)) / area;
                    let w1 = ((cc[0] - px) * (a[1] - py) - (cc[1] - py) * (a[0] - px)) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let z = w0 * a[2] + w1 * b[2] + w2 * cc[2];
                    let zi = y * size + x;
                    if z > zbuf[zi] {
                        zbuf[zi] = z;
                        let o = ((oy + y) * w + ox + x) * 3;
                        img[o..o + 3].copy_from_slice(&col);
                    }
                }
            }
        }
    }
    img
}

/// Encodes row-major RGB bytes of a `w x h` image as PNG.
///
/// # Errors
/// The PNG encoder's message (only on inconsistent sizes).
pub fn encode_png(rgb: &[u8], w: usize, h: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| e.to_string())?;
        wr.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_colours_where_the_mesh_is() {
        // a square facing +z, red; the front view's centre must be red-ish, corners white
        let m = Mesh::from_triangles(
            vec![
                [-1.0, -1.0, 0.0],
                [1.0, -1.0, 0.0],
                [1.0, 1.0, 0.0],
                [-1.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let img = render(&m, &[[200, 0, 0]; 2], 64);
        let px = |x: usize, y: usize| &img[(y * 128 + x) * 3..(y * 128 + x) * 3 + 3];
        assert_eq!(px(32, 32), &[200, 0, 0]);
        assert_eq!(px(1, 1), &[255, 255, 255]);
        let png = encode_png(&img, 128, 128).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(palette(30).len(), 30);
        assert_ne!(palette(30)[21], palette(30)[22]);
    }
}
