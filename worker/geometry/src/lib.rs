//! STL models to wall particles (seed paper §2.2–2.3).
