# boresim: multi-stage image. The builder compiles the release binary; the runtime is Debian slim with a non-root
# user, the SQLite data directory as a volume, and a health check by the binary itself (`boresim healthcheck`).
#   docker build -t boresim .
#   docker run -p 8080:8080 -v boresim-data:/data boresim
# Scale-out: `-e BORESIM_DATABASE_URL=postgres://…` for `serve`, and `boresim worker` containers on the same URL
# (deploy/docker-compose.yml, profile `postgres`).

FROM rust:1.95-bookworm AS builder
WORKDIR /src
# dependencies first, so that source edits do not rebuild them: stub every target the manifest names (the bin,
# the lib, each [[bench]] and [[test]]: cargo refuses a manifest whose targets are missing), build, and let a failure
# fail the image (deploy/check.sh runs this same step on a copy of the tree in CI)
COPY Cargo.toml Cargo.lock ./
COPY .cargo .cargo
COPY deploy/stub-targets.sh deploy/stub-targets.sh
RUN sh deploy/stub-targets.sh && cargo build --release --locked --bin boresim
COPY . .
RUN touch src/main.rs src/lib.rs && cargo build --release --locked --bin boresim \
    && strip target/release/boresim

FROM debian:bookworm-slim AS runtime
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home boresim \
    && mkdir -p /data && chown 10001:10001 /data
COPY --from=builder /src/target/release/boresim /usr/local/bin/boresim
USER 10001:10001
ENV BORESIM_ADDR=0.0.0.0:8080 \
    BORESIM_DATA_DIR=/data \
    BORESIM_LOG_FORMAT=json
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=5s --start-period=15s --retries=3 CMD ["boresim", "healthcheck"]
ENTRYPOINT ["boresim"]
CMD ["serve"]
