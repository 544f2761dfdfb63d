//! toddler_kit
