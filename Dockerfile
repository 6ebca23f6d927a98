# Multi-stage build of the epec service. The build stage runs the same release build as
# the README (`cargo build --release --locked`); the runtime stage holds only the binary,
# runs as an unprivileged user, and keeps its SQLite database on a volume.
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY migrations ./migrations
COPY models ./models
COPY benches ./benches
COPY examples ./examples
COPY tests ./tests
RUN cargo build --release --locked --bin epec

FROM debian:bookworm-slim
RUN groupadd --system epec && useradd --system --gid epec --home-dir /var/lib/epec --shell /usr/sbin/nologin epec \
    && mkdir -p /var/lib/epec && chown epec:epec /var/lib/epec
COPY --from=build /src/target/release/epec /usr/local/bin/epec
USER epec
WORKDIR /var/lib/epec
VOLUME ["/var/lib/epec"]
ENV EPEC_DB=/var/lib/epec/epec.db \
    EPEC_BIND=0.0.0.0:8080 \
    RUST_LOG=info
EXPOSE 8080
ENTRYPOINT ["/usr/local/bin/epec"]
CMD ["serve"]
