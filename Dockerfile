# One image for every service; the compose file and deploy/k8s pick the process by command.
FROM node:20-slim AS web
WORKDIR /src
COPY clients/web/package.json clients/web/package-lock.json clients/web/
RUN cd clients/web && npm ci --no-audit --no-fund
COPY proto proto
COPY clients/web clients/web
RUN cd clients/web && npm run build

FROM python:3.11-slim
ENV PIP_NO_CACHE_DIR=1 PYTHONUNBUFFERED=1 MM_DATA_DIR=/data MM_CACHE_DIR=/cache
WORKDIR /app
COPY pyproject.toml README.md ./
COPY magicmirror magicmirror
COPY services services
COPY clients/python clients/python
COPY proto proto
# Editable: the gateway serves proto/ and clients/web/dist from the source tree. gcc only while
# pip compiles the Cython loops (magicmirror/*/*.pyx); the image keeps the compiled modules.
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && pip install -e . && apt-get purge -y gcc libc6-dev && apt-get autoremove -y && rm -rf /var/lib/apt/lists/* \
    && python -m magicmirror.cli.main models fetch
COPY --from=web /src/clients/web/dist clients/web/dist
EXPOSE 8000
CMD ["python", "-m", "services.gateway"]
