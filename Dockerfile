# Multi-stage build of the epec service. The build stage runs the README's release build
# (`cargo build --release --locked`); the runtime stage holds only the stripped binary,
# runs as an unprivileged user, and keeps its SQLite database on a volume.
FROM rust:1.95-bookworm AS build
WORKDIR /src
# The symbol table is dropped at link time: the runtime image needs no symbols. Set before
# the first build, because a profile change would rebuild the cached dependencies.
ENV CARGO_PROFILE_RELEASE_STRIP=symbols
# Dependencies first, built from the manifest and lock file alone with stand-in sources,
# so that a change to the sources does not rebuild them. Cargo.toml names three benches;
# stand-ins keep the manifest valid.
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \
    && echo 'fn main() {}' > src/main.rs \
    && touch src/lib.rs \
    && for b in geometry ik_latency simulation; do echo 'fn main() {}' > "benches/$b.rs"; done \
    && cargo build --release --locked --bin epec
COPY src ./src
COPY migrations ./migrations
COPY models ./models
# COPY keeps the context's modification times, which can be older than the stand-ins':
# touch the crate roots so cargo rebuilds the crate itself.
RUN touch src/main.rs src/lib.rs \
    && cargo build --release --locked --bin epec \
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
