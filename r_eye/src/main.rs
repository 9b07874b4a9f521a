//! R_EYE (thesis I D, chapter II): the right image's spatial network of regions.
fn main() -> std::process::ExitCode {
    l_eye::main(protocol::Side::Right)
}
