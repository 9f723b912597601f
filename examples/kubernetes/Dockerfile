# The image of examples/kubernetes/sweep-job.yaml: the safeflight binary and the shipped
# experiments and scenarios. From the repository's root:
#
#   docker build -f examples/kubernetes/Dockerfile -t safeflight:latest .
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin safeflight

FROM debian:bookworm-slim
COPY --from=build /src/target/release/safeflight /usr/local/bin/safeflight
COPY experiments /experiments
COPY scenarios /scenarios
COPY assets /assets
ENTRYPOINT ["safeflight"]
