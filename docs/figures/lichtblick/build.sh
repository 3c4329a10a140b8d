#!/bin/bash
# Build Lichtblick web app (prod) from /tmp/lb
cd /tmp/lb
export COREPACK_NPM_REGISTRY=https://registry.npmjs.org COREPACK_ENABLE_DOWNLOAD_PROMPT=0
export NODE_OPTIONS=--max-old-space-size=8192
date
time yarn web:build:${1:-prod}
echo "rc=$?"
date
