# Lint config for api_schema/openapi.json (tests/integration/openapi_lint.test.sh).
extends:
  - recommended
rules:
  # /health is the one operation without a 4xx answer: it takes no input and needs no token.
  operation-4xx-response: off
