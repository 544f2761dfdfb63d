//! toddler_msgs
