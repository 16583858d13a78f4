//! drl-nn
