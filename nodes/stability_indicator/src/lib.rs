//! toddler_stability
