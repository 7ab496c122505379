//! The clutchwork component library.
