//! # behave-net
//!
//! The BEHAVE network: an IF-Net-style 3D CNN predicting distances, body parts, correspondences and object orientation; training and inference on burn.
