//! Poisson-disk sampling of a triangulated surface (the paper's ref. 22, Bridson 2007).
//!
//! Bridson's method grows samples from an active list by trying candidates in the annulus
//! [r, 2r] around each active sample and rejecting those closer than r to an accepted one, with
//! a background grid of cell r/√3 so that the test is O(1). A general triangle mesh has no
//! parametrisation in which to draw the annulus, so candidates are drawn instead on the
//! triangles themselves (uniform by area, in random order) and tested against the same
//! background grid: dart throwing with Bridson's grid. With 25 candidates per sample the
//! result is nearly maximal: every point of the surface lies within about 1.1 r of a sample.

use bevy::math::Vec3;

/// A triangle soup in some frame (m), with the unit normal of each triangle pointing out of
/// the solid.
#[derive(Clone, Debug, Default)]
pub struct SurfaceMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Vec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    /// Area (m²) and unit normal (by winding, counter-clockwise seen from outside).
    fn triangle(&self, t: [u32; 3]) -> (Vec3, Vec3, Vec3, f32, Vec3) {
        let [a, b, c] = t.map(|i| self.vertices[i as usize]);
        let n = (b - a).cross(c - a);
        let len = n.length();
        (
            a,
            b,
            c,
            0.5 * len,
            if len > 0.0 { n / len } else { Vec3::ZERO },
        )
    }

    /// Total area (m²).
    pub fn area(&self) -> f32 {
        self.triangles.iter().map(|&t| self.triangle(t).3).sum()
    }

    /// Signed volume (m³); negative when the winding points the normals inward.
    pub fn signed_volume(&self) -> f32 {
        self.triangles
            .iter()
            .map(|&t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }
}

/// Small deterministic generator (SplitMix64), so that a shape always gets the same samples.
struct SplitMix(u64);

impl SplitMix {
    fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Poisson-disk samples (position, outward unit normal) of `mesh` with no two samples closer
/// than `radius` (m). `candidates_per_sample` candidates are drawn per expected sample (≥ 20
/// leaves no gap wider than about 1.1 `radius`).
pub fn poisson_disk_samples(
    mesh: &SurfaceMesh,
    radius: f32,
    candidates_per_sample: f32,
) -> Vec<(Vec3, Vec3)> {
    let area = mesh.area();
    if !(area > 0.0 && radius > 0.0) {
        return Vec::new();
    }
    // Random sequential packing reaches ≈ 0.7 samples per r².
    let expected = 0.7 * area / (radius * radius);
    let total = (expected * candidates_per_sample).ceil().max(1.0) as usize;
    let mut rng = SplitMix(0x5EED_u64 ^ mesh.triangles.len() as u64);
    // Candidates: ⌊share⌋ per triangle plus one more with the fractional probability.
    let mut cand: Vec<(Vec3, Vec3)> = Vec::with_capacity(total + mesh.triangles.len());
    for &t in &mesh.triangles {
        let (a, b, c, ta, n) = mesh.triangle(t);
        if ta <= 0.0 {
            continue;
        }
        let share = total as f32 * ta / area;
        let mut k = share.floor() as usize;
        if rng.next_f32() < share - share.floor() {
            k += 1;
        }
        for _ in 0..k {
            let (u, v) = (rng.next_f32().sqrt(), rng.next_f32());
            cand.push((a * (1.0 - u) + b * (u * (1.0 - v)) + c * (u * v), n));
        }
    }
    // Random order (Fisher–Yates), so that no triangle is favoured.
    for i in (1..cand.len()).rev() {
        let j = ((rng.next_f32() * (i + 1) as f32) as usize).min(i);
        cand.swap(i, j);
    }
    // Background grid of cell r/√3: at most one sample per cell; a conflict is within
    // two cells each way.
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for &(p, _) in &cand {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let cell = radius / 3f32.sqrt();
    let dims = ((hi - lo) / cell).floor().as_ivec3() + 1;
    let cells = dims.x as usize * dims.y as usize * dims.z as usize;
    let mut grid = vec![u32::MAX; cells];
    let index = |p: Vec3| {
        let c = ((p - lo) / cell)
            .floor()
            .as_ivec3()
            .clamp(bevy::math::IVec3::ZERO, dims - 1);
        (
            c,
            (c.z as usize * dims.y as usize + c.y as usize) * dims.x as usize + c.x as usize,
        )
    };
    let r2 = radius * radius;
    let mut out: Vec<(Vec3, Vec3)> = Vec::new();
    for &(p, n) in &cand {
        let (c, slot) = index(p);
        if grid[slot] != u32::MAX {
            continue;
        }
        let mut free = true;
        'search: for z in (c.z - 2).max(0)..=(c.z + 2).min(dims.z - 1) {
            for y in (c.y - 2).max(0)..=(c.y + 2).min(dims.y - 1) {
                for x in (c.x - 2).max(0)..=(c.x + 2).min(dims.x - 1) {
                    let s = grid[(z as usize * dims.y as usize + y as usize) * dims.x as usize
                        + x as usize];
                    if s != u32::MAX && out[s as usize].0.distance_squared(p) < r2 {
                        free = false;
                        break 'search;
                    }
                }
            }
        }
        if free {
            grid[slot] = out.len() as u32;
            out.push((p, n));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square() -> SurfaceMesh {
        SurfaceMesh {
            vertices: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, 1.0), Vec3::Z],
            triangles: vec![[0, 2, 1], [0, 3, 2]],
        }
    }

    /// No two samples closer than r, and every point of the square within r of a sample
    /// (nearly maximal: within 1.15 r), with the density of random sequential packing.
    #[test]
    fn samples_are_poisson_disk_and_maximal() {
        let mesh = unit_square();
        let r = 0.04;
        let s = poisson_disk_samples(&mesh, r, 30.0);
        for (i, a) in s.iter().enumerate() {
            for b in &s[i + 1..] {
                assert!(a.0.distance(b.0) >= r * 0.999);
            }
            assert!((a.1 - Vec3::Y).length() < 1e-6, "normal {:?}", a.1);
        }
        let mut worst = 0.0f32;
        for i in 0..=50 {
            for k in 0..=50 {
                let q = Vec3::new(i as f32 / 50.0, 0.0, k as f32 / 50.0);
                let d = s.iter().map(|p| p.0.distance(q)).fold(f32::MAX, f32::min);
                worst = worst.max(d);
            }
        }
        assert!(worst < 1.15 * r, "largest gap {worst} for r {r}");
        let density = s.len() as f32 * r * r;
        assert!((0.55..0.8).contains(&density), "density {density} per r²");
    }
}
