# One image with both binaries (the server and the worker), built from the
# repository root: docker compose -f deploy/compose/compose.yaml build
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p aerosph-server -p aerosph-worker \
 && cp target/release/aerosph-server target/release/aerosph-worker /usr/local/bin/

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* && useradd --system --home /var/lib/aerosph aerosph
COPY --from=build /usr/local/bin/aerosph-server /usr/local/bin/aerosph-worker /usr/local/bin/
USER aerosph
WORKDIR /var/lib/aerosph
