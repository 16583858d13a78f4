//! The `drl` command line.
fn main() {
    println!("drl: the command line is coming");
}
