//! `antisway completions SHELL` and `antisway manpage`: the shell completions and the
//! manual page, generated from the command line's own clap definitions, so they cannot
//! drift from it. The package ships both (deploy/debian/, kept current by
//! tests/offline/deploy/debian_package.rs, which regenerates them and compares).

use std::io::Write;

use clap::{Args, Command};
use clap_complete::Shell;

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: Shell,
}

#[derive(Debug, Args)]
pub struct ManpageArgs {}

/// Writes the completion script of `shell` for `cmd` to stdout.
pub fn completions(args: CompletionsArgs, mut cmd: Command) -> anyhow::Result<()> {
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "antisway", &mut out);
    std::io::stdout().lock().write_all(&out)?;
    Ok(())
}

/// Writes the roff manual page antisway(1) of `cmd` to stdout: the synopsis, every
/// subcommand with its options, the exit codes and the files.
pub fn manpage(_args: ManpageArgs, cmd: Command) -> anyhow::Result<()> {
    let cmd = cmd.long_about(
        "antisway runs beside a quay-side container crane PLC: every control cycle it reads \
         the trolley, hoist and load cell over Modbus TCP and writes a trolley acceleration \
         command that damps the container's sway. The other subcommands simulate the PLC, \
         commission the sway model and check the settings.",
    );
    let mut out = Vec::new();
    let man = clap_mangen::Man::new(cmd.clone());
    man.render_title(&mut out)?;
    man.render_name_section(&mut out)?;
    man.render_synopsis_section(&mut out)?;
    man.render_description_section(&mut out)?;
    man.render_options_section(&mut out)?;
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        let name = sub.get_name();
        writeln!(out, ".SH \"ANTISWAY {}\"", name.to_uppercase())?;
        let sub = sub.clone().bin_name(format!("antisway {name}"));
        let sub_man = clap_mangen::Man::new(sub.clone());
        let mut section = Vec::new();
        sub_man.render_synopsis_section(&mut section)?;
        sub_man.render_description_section(&mut section)?;
        sub_man.render_options_section(&mut section)?;
        // The sub-sections become paragraphs of this subcommand's section.
        let text = String::from_utf8_lossy(&section).replace(".SH ", ".SS ");
        out.extend_from_slice(text.as_bytes());
    }
    out.extend_from_slice(
        br#".SH "EXIT STATUS"
.TP
0
success (the daemon: stopped by SIGTERM after writing the bypass status word)
.TP
1
an error at run time (the message says which)
.TP
2
a bad argument or setting: the message names the key; restarting cannot fix it
.TP
3
a listen address that is in use or cannot be bound
.SH FILES
.TP
/etc/antisway/antisway.toml
the settings (one crane per host); /etc/antisway/CRANE.toml for antisway@CRANE
.TP
/var/lib/antisway/recordings
the flight recordings (FAULT and SIGUSR1 dumps, continuous files)
.TP
/usr/share/doc/antisway/
operations, PLC contract, commissioning and the alert runbook
.SH SIGNALS
SIGTERM and SIGINT stop the daemon after it has written the bypass status word. SIGUSR1
writes the flight recording. SIGHUP and SIGUSR2 are ignored with a log line.
.SH "SEE ALSO"
systemctl(1), journalctl(1)
"#,
    );
    man.render_version_section(&mut out)?;
    std::io::stdout().lock().write_all(&out)?;
    Ok(())
}
