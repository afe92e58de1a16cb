//! Prints the controller's default settings as the `[controller]` TOML section
//! (for config/default.toml): `cargo run --example controller_defaults`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = antisway::control::ControllerSettings::default();
    s.validate()?;
    let text = toml::to_string(&s)?;
    let mut section = String::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix('[') {
            section += &format!("[controller.{rest}\n");
        } else {
            section += line;
            section.push('\n');
        }
    }
    println!("[controller]\n{section}");
    Ok(())
}
