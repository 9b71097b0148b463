//! TODO(geom helper)
