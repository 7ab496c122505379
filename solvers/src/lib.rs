//! The clutchwork hybrid simulation engine.
