# Print an optspec for argparse to handle cmd's options that are independent of any subcommand.
function __fish_antisway_global_optspecs
    string join \n h/help V/version
end

function __fish_antisway_needs_command
    # Figure out if the current invocation already has a command.
    set -l cmd (commandline -opc)
    set -e cmd[1]
    argparse -s (__fish_antisway_global_optspecs) -- $cmd 2>/dev/null
    or return
    if set -q argv[1]
        # Also print the command, so this can be used to figure out what it is.
        echo $argv[1]
        return 1
    end
    return 0
end

function __fish_antisway_using_subcommand
    set -l cmd (__fish_antisway_needs_command)
    test -z "$cmd"
    and return 1
    contains -- $cmd[1] $argv
end

complete -c antisway -n "__fish_antisway_needs_command" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_needs_command" -s V -l version -d 'Print version'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "freq" -d 'Sway and stretch frequencies: Eq. 1 (rigid) vs Eq. 47 (elastic) vs Eq. 46'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "run" -d 'The daemon: Modbus TCP to the PLC, control cycle, metrics on HTTP (systemd runs this)'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "demo" -d 'Simulated PLC + daemon on loopback: a container move in bypass, then with anti-sway'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "calibrate" -d 'Fit the crane\'s sway model (k, J, rope-length offset) to recorded free sways'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "health" -d 'Ask a running daemon\'s /healthz (or /readyz): exit 0 when it answers ok (container health checks; no curl needed)'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "check-config" -d 'Validate the settings and print the effective values (exit 2 with the key named)'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "sim" -d 'The simulated crane PLC: a Modbus TCP server backed by the nonlinear plant'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "simulate" -d 'Offline closed-loop runs of the controller variants on the nonlinear model'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "study" -d 'Reproduce the paper\'s validation (Figs. 4-6): nonlinear model, pulse, FFT, plots'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "completions" -d 'Print the shell completion script (bash, zsh, fish, elvish, powershell) to stdout'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "manpage" -d 'Print the antisway(1) manual page (roff) to stdout'
complete -c antisway -n "__fish_antisway_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l length -d 'Unstretched cable length(s) [m]: a value, a comma list, or start:stop:step (stop included), e.g. `25`, `15,25,35`, `15:35:5`' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l mass -d 'Suspended mass(es) [kg] (what the load cell reads), same syntax as --length' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l config -d 'TOML file whose [crane] table sets crane parameters (d, w, r, k, gyration_radius, g); keys not given keep the paper\'s values; flags below override the file. Its `[controller] frequency_model` picks the daemon\'s formula (default "elastic")' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l d -d 'Trolley sheave spacing [m]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l w -d 'Spreader sheave spacing [m]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l r -d 'Spreader sheave line to payload centre of mass [m]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l k -d 'Stiffness of one hoist cable [N/m]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l gyration-radius -d 'Payload radius of gyration in the sway plane [m]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l g -d 'Gravitational acceleration [m/s^2]' -r
complete -c antisway -n "__fish_antisway_using_subcommand freq" -l format -d 'Output format' -r -f -a "table\t''
csv\t''
json\t''"
complete -c antisway -n "__fish_antisway_using_subcommand freq" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand run" -l config -d 'Settings file (TOML). Default: /etc/antisway/antisway.toml if present, else config/default.toml if present, else built-in defaults. ANTISWAY__SECTION__KEY environment variables override it' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand run" -l bench-seconds -d 'Bench mode: run this many seconds, then print cycle timing, CPU and RSS and exit' -r
complete -c antisway -n "__fish_antisway_using_subcommand run" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand demo" -l speed -d 'Crane time per wall-clock time (0.5 to 10). 2 finishes in about 85 s' -r
complete -c antisway -n "__fish_antisway_using_subcommand demo" -l out -d 'Where the plot and the CSV go' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand demo" -l config -d 'Settings file (crane, controller, map, telemetry); same layering as `antisway run`' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand demo" -l forever -d 'After the two runs keep the sim (repeating container cycle) and the daemon running, metrics served on telemetry.bind, until Ctrl-C'
complete -c antisway -n "__fish_antisway_using_subcommand demo" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -l config -d 'Settings the crane ran with (the model before calibration, the register map)' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -l out -d 'Where to write the calibrated settings (a TOML with `[crane]` and `[plc.map]`)' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -l min-amplitude-mrad -d 'Smallest sway amplitude worth timing [mrad]' -r
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -l min-duration -d 'Shortest free-sway stretch used [s]' -r
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -l max-records -d 'Most records read from all the files together (memory: about 112 bytes each; the default, 4 million, is 11 hours at 100 Hz, about 450 MB)' -r
complete -c antisway -n "__fish_antisway_using_subcommand calibrate" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand health" -l url -d 'URL to ask, `http://HOST:PORT/PATH` (default: telemetry.bind of the settings, path /healthz, or /readyz with --ready)' -r
complete -c antisway -n "__fish_antisway_using_subcommand health" -l config -d 'Settings file whose telemetry.bind is asked (ignored with --url)' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand health" -l timeout-ms -d 'Give up after this many milliseconds' -r
complete -c antisway -n "__fish_antisway_using_subcommand health" -l ready -d 'Ask /readyz (anti-sway working: PLC connected, cycling, not in FAULT) instead of /healthz (the process serves HTTP)'
complete -c antisway -n "__fish_antisway_using_subcommand health" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand check-config" -l config -d 'Settings file (TOML). Default: /etc/antisway/antisway.toml if present, else config/default.toml if present, else built-in defaults. ANTISWAY__SECTION__KEY environment variables override it' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand check-config" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l config -d 'Settings file (TOML); its [sim], [plc.map] and [crane] sections apply. Default: /etc/antisway/antisway.toml if present, else config/default.toml if present, else built-in defaults; ANTISWAY__SECTION__KEY environment variables override it' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l bind -d 'Modbus TCP listen address (sim.bind), e.g. 127.0.0.1:5020; port 0 = any free port' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l speed -d 'Crane time per wall-clock time (sim.speed), 0.01 ..= 100' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l scenario -d 'Scenario file with the operator program (sim.scenario_file)' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l control-word -d 'PLC control word at start (sim.control_word): 0 off, 1 enable, 3 enable + shadow; decimal or 0x hex' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l watchdog-ms -d 'Daemon-heartbeat watchdog [ms of wall time] (sim.watchdog_ms)' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l demand -d 'A fixed operator trolley demand [m/s^2] instead of the scenario\'s program' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l metrics -d 'Serve the simulator\'s own /metrics and /healthz on this address (e.g. 127.0.0.1:9188): scan time, connected clients, requests. Off by default' -r
complete -c antisway -n "__fish_antisway_using_subcommand sim" -l no-sensor -d 'No sway sensor: the sway register reads NaN (or the map\'s sentinel)'
complete -c antisway -n "__fish_antisway_using_subcommand sim" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l scenario -d 'Scenario file (TOML), e.g. config/scenarios/grid_80t_15m.toml. Repeat the option to run several scenarios' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l variants -d 'Comma-separated controller variants, or "all"' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l out -d 'Directory for CSV time series, the metrics CSV and SVG plots' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l controller -d 'Controller settings (TOML, the keys of the daemon\'s [controller] section, without the section header) that every variant starts from; default: the tuned defaults' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l load-cell-error -d 'Load-cell gain error [%] (the reading is the true mass x (1 + PCT / 100)), replacing the scenario\'s `load_cell.gain_error_percent`. Repeat the option or give a list (`0,20,-20`): every scenario runs once per value' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l mode -d 'Drive every travel with the joystick or as a positioning (target) move, replacing the scenario\'s `operator.positioning`' -r -f -a "joystick\t'The operator drives; the anti-sway shapes the demand'
target\t'Positioning moves: the PLC gives the target, the anti-sway plans the move'
path\t'Path mode: trolley and hoist together over the scenario\'s profile (its `[path]` section), against the sequential move, a skilled driver\'s overlapped move and the rigid limit (docs/path.md)'"
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l drive-lag -d 'True trolley drive lag [s] (`trolley.lag`); the controller keeps its nominal value' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l sensor-latency -d 'Sway-sensor latency [s] (`sensor.latency`)' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l sensor-noise -d 'Sway-sensor noise, standard deviation [rad] (`sensor.noise`)' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l period-error -d 'The plant\'s sway period this much longer than the controller\'s model [%] (`truth.period_error_percent`; negative: shorter). The controller keeps its model' -r
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l markdown -d 'Print the tables as Markdown (for docs/simulate.md)'
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l json -d 'Print every scenario x variant with all metrics and the goal verdict as JSON on stdout instead of the tables'
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l sensorless -d 'Run without a sway sensor (`sensor.present = false`): the controller must estimate'
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -l rigid-ropes -d 'Practically rigid ropes on the plant (`truth.rope_stiffness` = 1e9 N/m); the controller keeps its elastic model'
complete -c antisway -n "__fish_antisway_using_subcommand simulate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c antisway -n "__fish_antisway_using_subcommand study" -l out -d 'Directory for the CSV files and SVG plots (created if missing)' -r -F
complete -c antisway -n "__fish_antisway_using_subcommand study" -l step -d 'RK4 integration step [s]' -r
complete -c antisway -n "__fish_antisway_using_subcommand study" -l duration -d 'Crane time integrated per case [s]' -r
complete -c antisway -n "__fish_antisway_using_subcommand study" -l timing -d 'Print the wall time of the computation (all cases) to stderr'
complete -c antisway -n "__fish_antisway_using_subcommand study" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand completions" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand manpage" -s h -l help -d 'Print help'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "freq" -d 'Sway and stretch frequencies: Eq. 1 (rigid) vs Eq. 47 (elastic) vs Eq. 46'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "run" -d 'The daemon: Modbus TCP to the PLC, control cycle, metrics on HTTP (systemd runs this)'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "demo" -d 'Simulated PLC + daemon on loopback: a container move in bypass, then with anti-sway'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "calibrate" -d 'Fit the crane\'s sway model (k, J, rope-length offset) to recorded free sways'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "health" -d 'Ask a running daemon\'s /healthz (or /readyz): exit 0 when it answers ok (container health checks; no curl needed)'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "check-config" -d 'Validate the settings and print the effective values (exit 2 with the key named)'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "sim" -d 'The simulated crane PLC: a Modbus TCP server backed by the nonlinear plant'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "simulate" -d 'Offline closed-loop runs of the controller variants on the nonlinear model'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "study" -d 'Reproduce the paper\'s validation (Figs. 4-6): nonlinear model, pulse, FFT, plots'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "completions" -d 'Print the shell completion script (bash, zsh, fish, elvish, powershell) to stdout'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "manpage" -d 'Print the antisway(1) manual page (roff) to stdout'
complete -c antisway -n "__fish_antisway_using_subcommand help; and not __fish_seen_subcommand_from freq run demo calibrate health check-config sim simulate study completions manpage help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
