//! BEHAVE's point-cloud filter boxes: the person box, the official per-class object cubes and
//! the template-derived cube for other objects (see the parent module's docs).

use behave_geom::TriMesh;

/// BEHAVE's person filter box, metres (x, y, z).
pub const PERSON_BOX: [f32; 3] = [1.5, 2.5, 1.5];
/// Object filter box when no template is known, metres.
pub const DEFAULT_OBJECT_BOX: [f32; 3] = [1.5, 1.5, 1.5];

/// BEHAVE's `object_dimensions` (behave-dataset `tools/pc_filter.py`), metres, cube sides.
const OBJECT_DIMENSIONS: [(&str, f32); 24] = [
    ("backpack", 0.8),
    ("basketball", 0.5),
    ("boxlarge", 0.8),
    ("boxlong", 1.0),
    ("boxmedium", 0.7),
    ("boxsmall", 0.5),
    ("boxtiny", 0.5),
    ("chair", 1.0),
    ("chairwood", 1.0),
    ("chairblack", 1.0),
    ("keyboard", 0.8),
    ("monitor", 0.8),
    ("plasticcontainer", 0.8),
    ("stool", 0.8),
    ("suitcase", 0.8),
    ("table", 1.2),
    ("tablesmall", 1.2),
    ("tablesquare", 1.2),
    ("toolbox", 0.5),
    ("trashbin", 0.6),
    ("yogaball", 1.0),
    ("sports ball", 1.0),
    ("yogamat", 1.0),
    ("shapenet", 1.5),
];

/// The official filter box of object category `category` (metres), as BEHAVE's
/// `tools/rgbd2pclouds.py` picks it: the name is first converted like `get_obj_name(convert=True)`
/// (`*chair*` → `chair`, `*ball*` → `sports ball`, so `basketball` uses 1.0 m, not its own 0.5 m
/// entry), then looked up in `object_dimensions`. `None` for a category outside the table.
pub fn official_object_box(category: &str) -> Option<[f32; 3]> {
    let key = if category.contains("chair") {
        "chair"
    } else if category.contains("ball") {
        "sports ball"
    } else {
        category
    };
    OBJECT_DIMENSIONS.iter().find(|(n, _)| *n == key).map(|&(_, s)| [s; 3])
}

/// The filter box of object `category` with template `template`: the official box
/// ([`official_object_box`]) for a BEHAVE category, else a cube of side 1.5 × the template's
/// bounding-box diagonal (any rotation of the object fits in a cube of side = diagonal; the extra
/// half absorbs a median pulled off-centre by occlusion), else [`DEFAULT_OBJECT_BOX`].
pub fn object_box(category: &str, template: &TriMesh) -> [f32; 3] {
    if let Some(b) = official_object_box(category) {
        return b;
    }
    template_box(template)
}

/// A cube of side 1.5 × the bounding-box diagonal of `template` ([`DEFAULT_OBJECT_BOX`] if empty).
pub fn template_box(template: &TriMesh) -> [f32; 3] {
    if template.vertices.is_empty() {
        return DEFAULT_OBJECT_BOX;
    }
    let (lo, hi) = template.bounds();
    let d = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    [1.5 * d; 3]
}
