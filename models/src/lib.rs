//! The paper models.
