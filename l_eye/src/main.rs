//! L_EYE (thesis I D, chapter II): the left image's spatial network of regions.
fn main() -> std::process::ExitCode {
    l_eye::main(protocol::Side::Left)
}
