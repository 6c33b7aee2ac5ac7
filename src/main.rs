//! vibrotwin: controller and digital twin of a finned vibratory conveyor.
fn main() {}
