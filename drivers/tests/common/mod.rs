//! What the drivers' integration tests share.
#![allow(dead_code)]

pub mod counting;
