# antisway container image: one binary, used for both the daemon (`antisway run`) and the
# simulated crane PLC (`antisway sim`). See deploy/compose/ and docs/operations.md.
#
#   docker build -t antisway:dev .
#
# Stage 1: build. The toolchain matches the one the repository is developed and tested with.
# Every file the crate compiles from is copied here: the sources, the benches the manifest
# declares, and config/ (src/ include_str!s the scenarios under config/scenarios/).
# `deploy/docker_check.sh` (run by `cargo test --test deploy_docker`) replays this stage's
# COPY and RUN lines in a temp dir, so a missing file fails CI without a container engine.
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
# Dependency layer: the manifest and the lock file with stub sources, so the dependencies
# are compiled once and this layer stays cached until Cargo.toml or Cargo.lock change.
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \
 && echo 'fn main() {}' > src/main.rs \
 && touch src/lib.rs \
 && for b in control modbus model sim_plant telemetry; do echo 'fn main() {}' > benches/$b.rs; done \
 && cargo build --release --locked --bin antisway \
 && rm -rf src benches
COPY build.rs build.rs
COPY benches benches
COPY config config
COPY src src
# touch: the stubs above are newer than the copied sources (COPY keeps their mtimes), and
# cargo must not take the stub build for an up-to-date one.
RUN touch src/main.rs src/lib.rs \
 && cargo build --release --locked --bin antisway

# Stage 2: runtime. Same Debian release as the builder (glibc), nothing else installed.
FROM debian:bookworm-slim
# The image's user, and the one directory it writes: the flight recordings (recorder.dir,
# default /var/lib/antisway/recordings), owned by that user. It is a volume, so FAULT dumps
# outlive the container; a fresh named volume takes this owner and mode from the image.
RUN useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin antisway \
 && install -d -o antisway -g antisway -m 0750 /var/lib/antisway /var/lib/antisway/recordings
VOLUME /var/lib/antisway
COPY --from=build /src/target/release/antisway /usr/local/bin/antisway
# Settings lookup: --config FILE, else /etc/antisway/antisway.toml (mount one to configure a
# real crane), else config/default.toml relative to the working directory (shipped here).
COPY config /usr/share/antisway/config
WORKDIR /usr/share/antisway
USER antisway:antisway
# 9187: /metrics /healthz /readyz (daemon); 5020: Modbus TCP and 9188: /metrics /healthz
# (simulator).
EXPOSE 9187 5020 9188
# `antisway health` asks /healthz at the settings' telemetry.bind (0.0.0.0 asked on
# loopback): no curl in the image. The simulator's service overrides it (compose file).
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/antisway", "health"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/antisway"]
CMD ["run"]
