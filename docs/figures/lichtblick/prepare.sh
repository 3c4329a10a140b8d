#!/bin/bash
# Reproduce the source + dependency setup in /tmp/lb (see report for why each workaround exists)
set -e
R=/work/.mirror/lichtblick-suite+lichtblick/repo
mkdir -p /tmp/lb
# 3 binary fixtures are absent from the mirror (git archive fails on them): exclude them
git -C $R archive HEAD -- . ':!e2e/fixtures/assets/demo-shuffled.bag' \
  ':!packages/suite-base/src/test/fixtures/demo-shuffled.bag' \
  ':!packages/suite-desktop/resources/icon/BagIcon.afdesign' | tar -x -C /tmp/lb
cd /tmp/lb
# The reachable npm registry lacks 5 pinned versions; pin versions it has via yarn resolutions
python3 - <<'PY'
import json
p='/tmp/lb/package.json'; d=json.load(open(p))
d['resolutions'].update({"@lichtblick/tsconfig":"1.0.0","@lichtblick/eslint-plugin":"1.0.4",
  "@lichtblick/rosbag2-web":"1.0.0","@lichtblick/rosbag2":"1.0.0","flatbuffers_reflection":"0.0.7"})
json.dump(d,open(p,'w'),indent=2); open(p,'a').write('\n')
PY
corepack enable
export COREPACK_NPM_REGISTRY=https://registry.npmjs.org COREPACK_ENABLE_DOWNLOAD_PROMPT=0
export YARN_NPM_REGISTRY_SERVER=https://registry.npmjs.org
export ELECTRON_SKIP_BINARY_DOWNLOAD=1 PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 HUSKY=0
time yarn install
# @lichtblick/tsconfig 1.0.0 uses moduleResolution "node" (node10), an error (TS5107) under TypeScript 6
python3 - <<'PY'
import json
p='/tmp/lb/node_modules/@lichtblick/tsconfig/base.json'
s=open(p).read()
if 'ignoreDeprecations' not in s:
    s=s.replace('"compilerOptions": {','"compilerOptions": {\n    "ignoreDeprecations": "6.0",',1)
    open(p,'w').write(s)
PY
