//! Compute devices by name: `flex`, the pure-Rust CPU backend (always built), and `wgpu`, the GPU
//! backend (Vulkan/Metal/DX12/OpenGL through wgpu), built only with the cargo feature `wgpu`.

use burn::prelude::*;

use crate::error::{NetError, Result};

/// Names accepted by [`by_name`] in this build.
pub fn available() -> &'static [&'static str] {
    if cfg!(feature = "wgpu") { &["flex", "wgpu"] } else { &["flex"] }
}

/// The device called `name` (`flex` or `wgpu`); `wgpu` without the feature is an error saying how
/// to build it, and `wgpu` on a machine without a usable adapter (GPU or CPU Vulkan driver) is an
/// error saying what to install, not a panic at the first tensor.
pub fn by_name(name: &str) -> Result<Device> {
    match name {
        "flex" | "cpu" => Ok(Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" | "gpu" => wgpu(),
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

/// burn's default wgpu device (the adapter wgpu prefers: a high-power GPU first; a CPU driver such
/// as Mesa's lavapipe where there is no GPU; `CUBECL_WGPU_DEFAULT_DEVICE` overrides), initialised
/// once per process: burn's runtime can be initialised only once, so later calls reuse the first
/// call's outcome.
#[cfg(feature = "wgpu")]
fn wgpu() -> Result<Device> {
    static DEVICE: std::sync::OnceLock<std::result::Result<Device, String>> =
        std::sync::OnceLock::new();
    DEVICE.get_or_init(|| Device::wgpu_options().init().map_err(|e| e.to_string())).clone().map_err(
        |e| {
            NetError::Data(format!(
                "no usable wgpu adapter ({e}); without a GPU, a CPU Vulkan driver works (Debian: \
                 `apt-get install mesa-vulkan-drivers`, Mesa's lavapipe)"
            ))
        },
    )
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
