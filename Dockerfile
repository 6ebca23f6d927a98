# Multi-stage build of the epec service. The build stages run the README's release build
# (`cargo build --release --locked`); the runtime stage holds only the stripped binary,
# runs as an unprivileged user, and keeps its SQLite database on a volume.
#
# The dependency layer is cargo-chef's: the planner writes a recipe of the manifest and
# lock file (every target, benches and examples included, with stand-in sources), and the
# build stage cooks the dependencies from it. Adding a bench, an example or a binary
# changes the recipe, never breaks the build. `.ci/docker_replay.py` replays these stages
# on a host without Docker.
FROM rust:1.95-bookworm AS chef
RUN cargo install cargo-chef --version 0.1.78 --locked
WORKDIR /src

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS build
# The symbol table is dropped at link time: the runtime image needs no symbols. Set before
# the first build, because a profile change would rebuild the cached dependencies.
ENV CARGO_PROFILE_RELEASE_STRIP=symbols
COPY --from=planner /src/recipe.json recipe.json
RUN cargo chef cook --release --locked --bin epec --recipe-path recipe.json
COPY . .
RUN cargo build --release --locked --bin epec \
    && ./target/release/epec --version

FROM debian:bookworm-slim
# A fixed numeric id, so that volume permissions and USER resolve the same everywhere.
RUN groupadd --system --gid 10001 epec \
    && useradd --system --uid 10001 --gid epec --home-dir /var/lib/epec --shell /usr/sbin/nologin epec \
    && mkdir -p /var/lib/epec \
    && chown epec:epec /var/lib/epec
COPY --from=build /src/target/release/epec /usr/local/bin/epec
USER 10001:10001
WORKDIR /var/lib/epec
VOLUME ["/var/lib/epec"]
# RUST_LOG is the service's own default filter, as the README's configuration table says.
ENV EPEC_DB=/var/lib/epec/epec.db \
    EPEC_BIND=0.0.0.0:8080 \
    RUST_LOG=info,sqlx=warn,tower_http=warn
EXPOSE 8080
# The image has no curl: the binary asks itself (exit 0 healthy, 1 not).
HEALTHCHECK --interval=30s --timeout=10s --start-period=60s --retries=3 \
    CMD ["/usr/local/bin/epec", "healthcheck", "--url", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["/usr/local/bin/epec"]
CMD ["serve"]
