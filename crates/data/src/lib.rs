//! # behave-data
//!
//! The BEHAVE dataset layout: reading and writing captures, calibration, fits and splits; RGB-D lifting; contact annotation.
