//! The render scene's memory (issue 23, part 4; `docs/render.md`, "Memory"): a big mesh
//! of shared vertices holds well under 150 bytes per triangle, and a small one keeps its
//! triangles' edges and a wide tree for the shadow rays as well (the faster tests), about
//! 69 bytes more per triangle. Counted
//! from the arrays' capacities ([`RenderScene::geometry_bytes`]), so the figure does not
//! depend on the allocator or the machine.

#[path = "../../../examples/big_scene/glb.rs"]
#[allow(dead_code)]
mod big_sphere;

use elumination::render::RenderScene;

/// The scene's geometry bytes per triangle for a sphere of about `triangles`.
fn per_triangle(triangles: u64) -> (f64, usize) {
    let sphere = big_sphere::sphere_glb(triangles, false);
    let scene = RenderScene::from_gltf_slice(&sphere.bytes, None).unwrap();
    assert_eq!(scene.triangle_count(), sphere.triangles);
    assert_eq!(scene.degenerate_triangles(), 0);
    (
        scene.geometry_bytes() as f64 / scene.triangle_count() as f64,
        scene.triangle_count(),
    )
}

#[test]
fn a_big_mesh_holds_under_100_bytes_per_triangle_and_a_small_one_keeps_its_edges() {
    // Over the limit up to which the edges are kept (2^18 triangles).
    let (big, n) = per_triangle(300_000);
    assert!(n > 1 << 18, "{n} triangles");
    // Per triangle: its three vertex indices (12 B), its geometric normal (12 B), the
    // BVH's nodes (32 B each, about one per triangle), and half a vertex (position,
    // normal and UV: 32 B per vertex).
    assert!(
        (60.0..100.0).contains(&big),
        "{big:.1} bytes per triangle on {n} triangles"
    );
    let (small, m) = per_triangle(20_000);
    assert!(m < 1 << 18);
    eprintln!("geometry: {big:.1} B per triangle ({n}), {small:.1} ({m})");
    // The prepared triangles (a vertex and two edges, 36 bytes) and the shadow rays' wide
    // tree (132-byte nodes of four children, about one per four triangles: 33 bytes).
    assert!(
        (small - big - 69.0).abs() < 8.0,
        "{small:.1} bytes per triangle on {m} triangles against {big:.1} on {n}"
    );
}
