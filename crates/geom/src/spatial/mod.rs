//! Spatial queries: closest point on a triangle mesh (BVH, refit for moving meshes), inside/outside
//! sign for closed meshes, nearest neighbours between point sets, voxel occupancy grids.
//!
//! - [`MeshIndex`]: parry3d BVH over a [`TriMesh`](crate::TriMesh): closest point with face and
//!   barycentrics, parallel batches, refit after the vertices moved, signed distance.
//! - [`PointIndex`]: kiddo k-d tree over a point set: nearest, k nearest, radius search.
//! - [`VoxelGrid`]: BEHAVE-style occupancy grids (`linspace` grid points, nearest grid point per point).
//! - [`shapes`]: analytic meshes (UV sphere, box, displaced grid) for tests and benchmarks.

mod mesh_index;
mod point_index;
pub mod shapes;
mod triangle;
mod voxel;

pub use mesh_index::{ClosestPoint, MeshIndex};
pub use point_index::PointIndex;
pub use voxel::{TrilinearCorner, VoxelGrid, trilinear_corners};

#[cfg(test)]
mod tests;
