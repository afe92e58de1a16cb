# antisway container image: one binary, used for both the daemon (`antisway run`) and the
# simulated crane PLC (`antisway sim`). See deploy/compose/ and docs/operations.md.
#
#   docker build -t antisway:dev .
#
# Stage 1: build. The toolchain matches the one the repository is developed and tested with.
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
# Manifest first so the dependency layer is cached across source edits.
COPY Cargo.toml Cargo.lock ./
COPY benches benches
COPY src src
RUN cargo build --release --locked --bin antisway \
 && strip target/release/antisway

# Stage 2: runtime. Same Debian release as the builder (glibc), nothing else installed.
FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin antisway
COPY --from=build /src/target/release/antisway /usr/local/bin/antisway
# Settings lookup: --config FILE, else /etc/antisway/antisway.toml (mount one to configure a
# real crane), else config/default.toml relative to the working directory (shipped here).
COPY config /usr/share/antisway/config
WORKDIR /usr/share/antisway
USER antisway:antisway
# 9187: /metrics /healthz /readyz (daemon); 5020: Modbus TCP (simulator).
EXPOSE 9187 5020
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/antisway"]
CMD ["run"]
