//! `quadwalk-virtual`: the robot application on a simulated servo bus, in real time, over a
//! pseudo-terminal or loopback TCP. See the library's docs and the README.

fn main() {
    std::process::exit(quadwalk_virtual::cli::main());
}
