//! Triangle meshes (f32 storage, metres).

/// A triangle mesh or, with no faces, a point cloud.
///
/// Invariants: every face index is `< vertices.len()`; `colors`, when present, has one entry
/// per vertex. Coordinates are metres in whatever frame the owner documents.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, metres.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as counter-clockwise (outward normal by right-hand rule) vertex index triples.
    pub faces: Vec<[u32; 3]>,
    /// Optional per-vertex RGB colours.
    pub colors: Option<Vec<[u8; 3]>>,
}
