# `redocly lint proto/openapi.json` (run by the test command): the recommended rules, less two
# that do not fit this API.
extends:
  - recommended
rules:
  # /v1/health answers 200 or 503 and needs no token: it has no client error to document.
  operation-4xx-response: off
  # E405 is the answer to a method the document does not list, so no operation refers to it.
  no-unused-components: off
  # No licence has been chosen for the project yet.
  info-license: off
  # Every answer carries X-Request-Id (server/daemon/daemon.cpp sets it on each response, errors
  # included): every response, inline or a components.responses entry, must declare it.
  rule/response-headers-declared:
    subject:
      type: Response
    assertions:
      required:
        - headers
    message: every response declares its headers (X-Request-Id at least)
  rule/response-x-request-id:
    subject:
      type: HeadersMap
    where:
      - subject:
          type: Response
          property: headers
        assertions:
          defined: true
    assertions:
      required:
        - X-Request-Id
    message: every response declares the X-Request-Id header ($ref components/headers/XRequestId)
