//! toddler_bag
