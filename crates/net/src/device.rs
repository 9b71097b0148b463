//! Compute devices by name: `flex`, the pure-Rust CPU backend (always built), and `wgpu`, the GPU
//! backend (Vulkan/Metal/DX12/OpenGL through wgpu), built only with the cargo feature `wgpu`.

use burn::prelude::*;

use crate::error::{NetError, Result};

/// Names accepted by [`by_name`] in this build.
pub fn available() -> &'static [&'static str] {
    if cfg!(feature = "wgpu") { &["flex", "wgpu"] } else { &["flex"] }
}

/// The device called `name` (`flex` or `wgpu`); `wgpu` without the feature is an error saying how
/// to build it.
pub fn by_name(name: &str) -> Result<Device> {
    match name {
        "flex" | "cpu" => Ok(Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" | "gpu" => Ok(Device::wgpu(Default::default())),
        #[cfg(not(feature = "wgpu"))]
        "wgpu" | "gpu" => Err(NetError::Data(
            "this build has no GPU backend: rebuild with `cargo build --release --features wgpu`"
                .into(),
        )),
        other => Err(NetError::Data(format!(
            "unknown device `{other}` (available: {})",
            available().join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flex_is_always_there_and_unknown_names_are_refused() {
        assert!(by_name("flex").is_ok());
        let e = by_name("tpu").err().unwrap().to_string();
        assert!(e.contains("unknown device `tpu`"), "{e}");
        #[cfg(not(feature = "wgpu"))]
        assert!(by_name("wgpu").err().unwrap().to_string().contains("--features"));
    }
}
