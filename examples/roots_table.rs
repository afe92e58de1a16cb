use antisway::control::tuning::analyse;
fn main() {
    print!("c\\kc ");
    let kcs = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
    for k in kcs {
        print!("{k:>14}");
    }
    println!();
    for i in 1..20 {
        let c = i as f64 * 0.025;
        print!("{c:5.3}");
        for k in kcs {
            match analyse(k, c) {
                Some(r) => print!(
                    "  {:5.3}/{:6.3}{}",
                    r.damping,
                    r.abscissa,
                    if r.stable() { ' ' } else { '!' }
                ),
                None => print!("  {:>12}", "--"),
            }
        }
        println!();
    }
}
