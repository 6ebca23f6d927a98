openapi: 3.1.0
info:
  title: epec
  description: 'EPEC ground-operations planning for planetary rover arms: correction vectors from fiducial observations, corrected placements with a review workflow, and the geometry tools behind them. Units are in every field name; errors are RFC 9457 problem+json.'
  license:
    name: Apache-2.0
    identifier: Apache-2.0
  version: 0.1.0
paths:
  /healthz:
    get:
      tags:
      - service
      summary: Liveness and database check.
      operationId: health
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '503':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /metrics:
    get:
      tags:
      - service
      summary: |-
        Prometheus text exposition of the process's metrics: requests and latency histograms
        by route, method and status; database write latency; group-commit sizes; stored vectors.
      operationId: metrics_handler
      responses:
        '200':
          description: ''
          content:
            text/plain:
              schema:
                type: string
  /readyz:
    get:
      tags:
      - service
      summary: 'Readiness: the database answers a real query (the rovers it holds).'
      operationId: ready
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
        '503':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/audit:
    get:
      tags:
      - tokens
      summary: |-
        The audit trail: every mutation and every refused attempt, oldest first, filtered and
        paged.
      operationId: audit
      parameters:
      - name: principal
        in: query
        description: Token name.
        required: false
        schema:
          type: string
      - name: action
        in: query
        description: Action, e.g. `placement.approve`.
        required: false
        schema:
          type: string
      - name: resource
        in: query
        description: Resource, e.g. `/v1/placements/12`.
        required: false
        schema:
          type: string
      - name: since
        in: query
        description: Earliest time, RFC 3339 UTC, inclusive.
        required: false
        schema:
          type: string
      - name: until
        in: query
        description: Latest time, RFC 3339 UTC, exclusive.
        required: false
        schema:
          type: string
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000
          minimum: 1
      - name: cursor
        in: query
        description: '`next_cursor` of the previous page.'
        required: false
        schema:
          type: string
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/AuditPage'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/geometry/fk:
    post:
      tags:
      - geometry
      summary: Forward kinematics of a tool.
      operationId: fk
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/FkRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FkResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/geometry/ik:
    post:
      tags:
      - geometry
      summary: |-
        Inverse kinematics for `(x, y, z, azimuth, elevation)`; with a seed, the nearest
        solution in the seed's branch; with `all`, every solution.
      operationId: ik
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/IkRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IkSolutionDto'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/geometry/project:
    post:
      tags:
      - geometry
      summary: Project a rover-frame point through a camera.
      operationId: project
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ProjectRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProjectResponse'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/geometry/triangulate:
    post:
      tags:
      - geometry
      summary: Triangulate a pixel pair, with the position covariance for a pixel σ.
      operationId: triangulate
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TriangulateRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TriangulateResponse'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/geometry/unproject:
    post:
      tags:
      - geometry
      summary: Unproject a pixel to a ray.
      operationId: unproject
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/UnprojectRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/UnprojectResponse'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/observations/{id}:
    get:
      tags:
      - observations
      summary: One observation.
      operationId: get_observation
      parameters:
      - name: id
        in: path
        description: Observation id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/placements/{id}:
    get:
      tags:
      - placements
      summary: One placement with its history and verifications.
      operationId: get_placement
      parameters:
      - name: id
        in: path
        description: Placement id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/placements/{id}/approve:
    post:
      tags:
      - placements
      summary: Approve a proposed placement after review.
      operationId: approve
      parameters:
      - name: id
        in: path
        description: Placement id
        required: true
        schema:
          type: integer
          format: int64
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/placements/{id}/reject:
    post:
      tags:
      - placements
      summary: Reject a proposed or approved placement.
      operationId: reject
      parameters:
      - name: id
        in: path
        description: Placement id
        required: true
        schema:
          type: integer
          format: int64
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/placements/{id}/uplink:
    post:
      tags:
      - placements
      summary: Mark an approved placement as uplinked.
      operationId: uplink
      parameters:
      - name: id
        in: path
        description: Placement id
        required: true
        schema:
          type: integer
          format: int64
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/placements/{id}/verification:
    post:
      tags:
      - placements
      summary: |-
        Verify an uplinked placement from the fiducial seen after the move. Within the
        tolerance it is `verified`; otherwise `needs_iteration` with the next iteration proposed.
      operationId: verify
      parameters:
      - name: id
        in: path
        description: Placement id
        required: true
        schema:
          type: integer
          format: int64
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/VerificationRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/VerificationResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers:
    get:
      tags:
      - rovers
      summary: List the rovers with their current model versions.
      operationId: list_rovers
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverList'
    post:
      tags:
      - rovers
      summary: Register a rover with its arm model (version 1) and stereo pairs.
      operationId: create_rover
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CreateRoverRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverDetail'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}:
    get:
      tags:
      - rovers
      summary: One rover with its current arm model and stereo pairs.
      operationId: get_rover
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverDetail'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/arm-models:
    post:
      tags:
      - rovers
      summary: |-
        Register a new arm-model version (history is kept; observations and plans record the
        version they used).
      operationId: add_arm_model
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ArmModelRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ArmModelVersion'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/corrections:
    get:
      tags:
      - observations
      summary: 'Correction history: by location (`near` + `radius_m`), sol range, paged by id.'
      operationId: list_corrections
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      - name: near
        in: query
        description: '`X,Y,Z` in metres: only vectors anchored within `radius_m` of it.'
        required: false
        schema:
          type: string
      - name: radius_m
        in: query
        description: Radius for `near`, metres (required with it).
        required: false
        schema:
          type: number
          format: double
      - name: sol_min
        in: query
        description: First sol, inclusive.
        required: false
        schema:
          type: integer
          format: int64
      - name: sol_max
        in: query
        description: Last sol, inclusive.
        required: false
        schema:
          type: integer
          format: int64
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
      - name: cursor
        in: query
        description: '`next_cursor` of the previous page.'
        required: false
        schema:
          type: string
      - name: accepted_only
        in: query
        description: Only vectors that may be applied.
        required: false
        schema:
          type: boolean
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CorrectionPage'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/observations:
    post:
      tags:
      - observations
      summary: |-
        Post a fiducial observation: computes `p_kin`, `p_vis`, the correction and its quality,
        tests it against its neighbours, and stores both.
      operationId: create_observation
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ObservationRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/observations/batch:
    post:
      tags:
      - observations
      summary: |-
        Post a sol's observations at once: all are stored, or none (the first invalid one is
        named in the problem's `location`).
      operationId: create_observation_batch
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ObservationBatchRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationBatchResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/placements:
    post:
      tags:
      - placements
      summary: Plan a corrected placement for review.
      operationId: create_placement
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlacementRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/rovers/{rover}/stereo-pairs:
    post:
      tags:
      - rovers
      summary: Register a stereo pair, or a new version of one. Cameras are JPL text or JSON vectors.
      operationId: add_stereo_pair
      parameters:
      - name: rover
        in: path
        description: Rover name
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/StereoPairInput'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StereoPairVersion'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/tokens:
    get:
      tags:
      - tokens
      summary: Every token (revoked ones too), without secrets.
      operationId: list_tokens
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenList'
    post:
      tags:
      - tokens
      summary: Make a token; its secret is in this answer only.
      operationId: create_token
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TokenRequest'
        required: true
      responses:
        '201':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IssuedTokenDto'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '422':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/tokens/{name}:
    get:
      tags:
      - tokens
      summary: One token by name, without its secret.
      operationId: get_token
      parameters:
      - name: name
        in: path
        description: Token name
        required: true
        schema:
          type: string
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenInfoDto'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
  /v1/tokens/{name}/revoke:
    post:
      tags:
      - tokens
      summary: Revoke a token (within a second every request with it is refused).
      operationId: revoke_token
      parameters:
      - name: name
        in: path
        description: Token name
        required: true
        schema:
          type: string
      responses:
        '200':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenInfoDto'
        '404':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
        '409':
          description: ''
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemDoc'
components:
  schemas:
    ArmModelRequest:
      type: object
      description: '`POST /v1/rovers/{rover}/arm-models`.'
      required:
      - arm_model
      properties:
        arm_model:
          type: object
          description: An `epec-arm-model/1` document.
        expected_current_version:
          type:
          - integer
          - 'null'
          format: int64
          description: Refuse with 409 unless the current version is this.
      additionalProperties: false
    ArmModelVersion:
      type: object
      description: An arm-model version.
      required:
      - version
      - arm_model
      - created_at
      properties:
        arm_model:
          type: object
          description: The document.
        created_at:
          type: string
          description: RFC 3339.
        version:
          type: integer
          format: int64
          description: Version number.
    AuditEntry:
      type: object
      description: One audit row.
      required:
      - id
      - at
      - roles
      - action
      - method
      - path
      - resource
      - request_id
      - outcome
      - status
      properties:
        action:
          type: string
          description: What was attempted.
        at:
          type: string
          description: RFC 3339, when answered.
        detail:
          type:
          - string
          - 'null'
          description: Problem type slug of a refusal or failure.
        id:
          type: integer
          format: int64
          description: Row id (increasing).
        method:
          type: string
          description: HTTP method.
        outcome:
          type: string
          description: '`ok`, `replayed`, `refused` or `failed`.'
        path:
          type: string
          description: Request path.
        principal:
          type:
          - string
          - 'null'
          description: Token name; null when the request had no valid token.
        request_id:
          type: string
          description: Request id (`X-Request-Id`).
        resource:
          type: string
          description: What it was done to.
        roles:
          type: array
          items:
            type: string
          description: The token's roles.
        status:
          type: integer
          format: int64
          description: HTTP status answered.
    AuditPage:
      type: object
      description: '`GET /v1/audit`.'
      required:
      - items
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/AuditEntry'
          description: Oldest first.
        next_cursor:
          type:
          - string
          - 'null'
          description: Cursor of the next page, if there may be one.
    CameraInput:
      oneOf:
      - type: string
        description: The JPL camera-model file text.
      - $ref: '#/components/schemas/CameraJson'
        description: JSON vectors.
      description: 'A camera model: JPL text (as in a `.cahvore` file) or JSON vectors.'
    CameraJson:
      type: object
      description: A camera model as JSON vectors.
      required:
      - kind
      - c
      - a
      - h
      - v
      properties:
        a:
          type: array
          items:
            type: number
            format: double
          description: Unit optical axis.
        c:
          type: array
          items:
            type: number
            format: double
          description: Centre, metres.
        cahvore_type:
          type:
          - integer
          - 'null'
          format: int32
          description: CAHVORE type 1 (perspective), 2 (fisheye) or 3 (general).
          minimum: 0
        dimensions_px:
          type:
          - array
          - 'null'
          items:
            type: integer
            format: int32
            minimum: 0
          description: Image size `[width, height]`, pixels.
        e:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Entrance-pupil terms (CAHVORE).
        h:
          type: array
          items:
            type: number
            format: double
          description: Horizontal vector, pixels.
        kind:
          type: string
          description: '`cahv`, `cahvor` or `cahvore`.'
        linearity:
          type:
          - number
          - 'null'
          format: double
          description: CAHVORE linearity (type 3 only; 1 for type 1, 0 for type 2).
        o:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Unit distortion axis (CAHVOR, CAHVORE).
        r:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Radial distortion (CAHVOR, CAHVORE).
        v:
          type: array
          items:
            type: number
            format: double
          description: Vertical vector, pixels.
      additionalProperties: false
    CorrectionDto:
      type: object
      description: The correction a plan applies.
      required:
      - vector_m
      - policy
      - sources
      properties:
        max_distance_m:
          type:
          - number
          - 'null'
          format: double
          description: Reuse radius, metres.
        nearest_distance_m:
          type:
          - number
          - 'null'
          format: double
          description: Distance to the nearest applicable vector, metres.
        policy:
          type: string
          description: '`nearest`, `idw`, `none`, or `iteration` for a plan that follows a verification.'
        sources:
          type: array
          items:
            $ref: '#/components/schemas/SourceDto'
          description: The vectors used, nearest first.
        vector_m:
          type: array
          items:
            type: number
            format: double
          description: Added to the target position, metres.
    CorrectionItem:
      type: object
      description: A correction vector in the history.
      required:
      - id
      - sol
      - location_m
      - correction_m
      - correction_norm_m
      - accepted
      - observation_id
      - arm_model_version
      - stereo_pair
      - cell_key
      - created_at
      properties:
        accepted:
          type: boolean
          description: Whether it may be applied.
        arm_model_version:
          type: integer
          format: int64
          description: Arm-model version it was computed with.
        cell_key:
          type: integer
          format: int64
          description: 5 cm workspace-cell key.
        correction_m:
          type: array
          items:
            type: number
            format: double
          description: '`p_kin − p_vis`, metres.'
        correction_norm_m:
          type: number
          format: double
          description: Its length, metres.
        created_at:
          type: string
          description: RFC 3339.
        distance_m:
          type:
          - number
          - 'null'
          format: double
          description: Distance from `near`, metres (with `near` only).
        id:
          type: integer
          format: int64
          description: Correction id.
        location_m:
          type: array
          items:
            type: number
            format: double
          description: Anchor (`p_vis`), metres.
        observation_id:
          type: integer
          format: int64
          description: Source observation.
        sol:
          type: integer
          format: int64
          description: Sol of its observation.
        stereo_pair:
          $ref: '#/components/schemas/VersionRef'
          description: Stereo pair and version.
    CorrectionPage:
      type: object
      description: A page of correction history.
      required:
      - items
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/CorrectionItem'
          description: The vectors, by id.
        next_cursor:
          type:
          - string
          - 'null'
          description: Pass as `cursor` for the next page; null on the last.
    CreateRoverRequest:
      type: object
      description: '`POST /v1/rovers`.'
      required:
      - name
      - arm_model
      properties:
        arm_model:
          type: object
          description: An `epec-arm-model/1` document.
        display_name:
          type: string
          description: Human name.
        name:
          type: string
          description: Unique short name (lowercase letters, digits, `-` and `_`).
        notes:
          type: string
          description: Provenance notes.
        stereo_pairs:
          type: array
          items:
            $ref: '#/components/schemas/StereoPairInput'
          description: Its stereo pairs.
      additionalProperties: false
    EventDto:
      type: object
      description: One status change.
      required:
      - to_status
      - actor
      - sol
      - comment
      - at
      properties:
        actor:
          type: string
          description: Who.
        at:
          type: string
          description: RFC 3339.
        comment:
          type: string
          description: Why.
        from_status:
          type:
          - string
          - 'null'
          description: Before (null at creation).
        sol:
          type: integer
          format: int64
          description: Sol.
        to_status:
          type: string
          description: After.
    FkRequest:
      type: object
      description: 'The arm for `fk` and `ik`: a registered rover''s current model, or a model document.'
      required:
      - tool
      - joints_rad
      properties:
        arm_model:
          type:
          - object
          - 'null'
          description: Or an `epec-arm-model/1` document.
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joint angles, radians.
        rover:
          type:
          - string
          - 'null'
          description: Rover name (its current arm model).
        tool:
          type: string
          description: Tool name.
      additionalProperties: false
    FkResponse:
      type: object
      description: A tool pose.
      required:
      - position_m
      - rotation
      - azimuth_rad
      - elevation_rad
      properties:
        azimuth_rad:
          type: number
          format: double
          description: Azimuth, radians.
        elevation_rad:
          type: number
          format: double
          description: Elevation, radians.
        position_m:
          type: array
          items:
            type: number
            format: double
          description: Tool point, metres.
        rotation:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: Row-major rotation.
    FlagDto:
      type: object
      description: A quality flag.
      required:
      - code
      - message
      - rejects
      properties:
        code:
          type: string
          description: Stable code.
        message:
          type: string
          description: A sentence with the numbers.
        rejects:
          type: boolean
          description: True when the flag keeps the vector from being applied.
    Health:
      type: object
      description: '`GET /healthz`.'
      required:
      - status
      - version
      properties:
        status:
          type: string
          description: '`ok`.'
        version:
          type: string
          description: Crate version.
    IkRequest:
      type: object
      description: '`POST /v1/geometry/ik`.'
      required:
      - tool
      - target
      properties:
        all:
          type: boolean
          description: 'List every solution (`{"solutions": [...]}`), nearest the seed (or zero) first.'
        arm_model:
          type:
          - object
          - 'null'
          description: Or an `epec-arm-model/1` document.
        rover:
          type:
          - string
          - 'null'
          description: Rover name (its current arm model).
        seed_joints_rad:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: |-
            Keep this joint vector's branch and return the nearest solution (each angle at most
            100 rad in magnitude). With `all`, order the solutions by distance from it instead.
        target:
          $ref: '#/components/schemas/TargetPose'
          description: Target.
        tool:
          type: string
          description: Tool name.
      additionalProperties: false
    IkSolutionDto:
      type: object
      description: An IK solution.
      required:
      - joints_rad
      - position_residual_m
      - pointing_residual_rad
      - branch
      properties:
        branch:
          type: string
          description: Configuration branch.
        joint_change_rad:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: Solution minus seed, radians (seeded solves).
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joint angles, radians.
        pointing_residual_rad:
          type: number
          format: double
          description: Pointing residual, radians.
        position_residual_m:
          type: number
          format: double
          description: Position residual, metres.
    IssuedTokenDto:
      type: object
      description: 'A token just made: `token` is shown this once and stored only as a hash.'
      required:
      - name
      - roles
      - token
      - created_at
      properties:
        created_at:
          type: string
          description: RFC 3339.
        name:
          type: string
          description: Name.
        roles:
          type: array
          items:
            type: string
          description: Roles.
        token:
          type: string
          description: The bearer token.
    ObservationBatchRequest:
      type: object
      description: A batch of observations, stored all or nothing.
      required:
      - observations
      properties:
        observations:
          type: array
          items:
            $ref: '#/components/schemas/ObservationRequest'
          description: The observations.
      additionalProperties: false
    ObservationBatchResponse:
      type: object
      description: The response of a batch.
      required:
      - items
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/ObservationResponse'
          description: In request order.
    ObservationRequest:
      type: object
      description: A fiducial observation from one sol's stereo images.
      required:
      - sol
      - fiducial
      - joints_rad
      - stereo_pair
      - left_pixel
      - right_pixel
      properties:
        fiducial:
          type: string
          description: Fiducial tool-frame name.
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joint angles when the images were taken, radians.
        left_pixel:
          type: array
          items:
            type: number
            format: double
          description: Fiducial pixel, left image `(sample, line)`.
        right_pixel:
          type: array
          items:
            type: number
            format: double
          description: Fiducial pixel, right image.
        sol:
          type: integer
          format: int64
          description: Sol of the images.
        stereo_pair:
          type: string
          description: Stereo pair name.
      additionalProperties: false
    ObservationResponse:
      type: object
      description: A stored observation with what was computed from it.
      required:
      - id
      - rover
      - purpose
      - sol
      - fiducial
      - joints_rad
      - arm_model_version
      - stereo_pair
      - left_pixel
      - right_pixel
      - kinematic_position_m
      - stereo_position_m
      - correction_m
      - correction_norm_m
      - correction_id
      - ray_gap_m
      - convergence_angle_rad
      - range_m
      - reprojection_residual_px
      - predicted_sigma_m
      - accepted
      - flags
      - created_at
      properties:
        accepted:
          type: boolean
          description: Whether the vector may be applied.
        arm_model_version:
          type: integer
          format: int64
          description: Arm-model version used.
        convergence_angle_rad:
          type: number
          format: double
          description: Angle between the rays, radians.
        correction_id:
          type: integer
          format: int64
          description: Id of the stored correction vector.
        correction_m:
          type: array
          items:
            type: number
            format: double
          description: '`p_kin − p_vis`, metres.'
        correction_norm_m:
          type: number
          format: double
          description: Its length, metres.
        created_at:
          type: string
          description: RFC 3339.
        fiducial:
          type: string
          description: Fiducial.
        flags:
          type: array
          items:
            $ref: '#/components/schemas/FlagDto'
          description: Quality flags.
        id:
          type: integer
          format: int64
          description: Observation id.
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joint angles, radians.
        kinematic_position_m:
          type: array
          items:
            type: number
            format: double
          description: '`p_kin`, metres.'
        left_pixel:
          type: array
          items:
            type: number
            format: double
          description: Left pixel.
        predicted_sigma_m:
          type: number
          format: double
          description: Predicted position σ for 0.5 px of pixel noise, metres.
        purpose:
          type: string
          description: '`observation` or `verification`.'
        range_m:
          type: array
          items:
            type: number
            format: double
          description: Distance along each ray, metres.
        ray_gap_m:
          type: number
          format: double
          description: Stereo ray gap, metres.
        reprojection_residual_px:
          type: array
          items:
            type: number
            format: double
          description: Reprojection residual of `p_vis` in each eye, pixels.
        right_pixel:
          type: array
          items:
            type: number
            format: double
          description: Right pixel.
        rover:
          type: string
          description: Rover name.
        sol:
          type: integer
          format: int64
          description: Sol of the images.
        stereo_pair:
          $ref: '#/components/schemas/VersionRef'
          description: Stereo pair and version used.
        stereo_position_m:
          type: array
          items:
            type: number
            format: double
          description: '`p_vis` (the vector''s anchor), metres.'
    PixelTarget:
      type: object
      description: |-
        A target designated by its stereo pixels (triangulated with the named pair's current
        version) plus pointing.
      required:
      - stereo_pair
      - left_pixel
      - right_pixel
      - azimuth_rad
      - elevation_rad
      properties:
        azimuth_rad:
          type: number
          format: double
          description: Azimuth of the tool z-axis, radians.
        elevation_rad:
          type: number
          format: double
          description: Elevation of the tool z-axis, radians.
        left_pixel:
          type: array
          items:
            type: number
            format: double
          description: Target pixel in the left image.
        right_pixel:
          type: array
          items:
            type: number
            format: double
          description: Target pixel in the right image.
        stereo_pair:
          type: string
          description: Stereo pair name.
      additionalProperties: false
    PlacementRequest:
      type: object
      description: '`POST /v1/rovers/{rover}/placements`.'
      required:
      - sol
      - tool
      - target
      properties:
        actor:
          type:
          - string
          - 'null'
          description: Who proposes it (or the `X-Epec-Actor` header).
        comment:
          type:
          - string
          - 'null'
          description: Why.
        k:
          type:
          - integer
          - 'null'
          description: Neighbours for `idw` (default 4).
          minimum: 0
        max_distance_m:
          type:
          - number
          - 'null'
          format: double
          description: Reuse radius, metres (default 0.10).
        policy:
          type:
          - string
          - 'null'
          description: '`nearest` (default), `idw` or `none`.'
        sol:
          type: integer
          format: int64
          description: Sol the plan is made on.
        supersedes:
          type:
          - integer
          - 'null'
          format: int64
          description: A proposed or approved placement this one replaces.
        target:
          $ref: '#/components/schemas/TargetInput'
          description: The designated target.
        tolerance_m:
          type:
          - number
          - 'null'
          format: double
          description: Accuracy the placement must reach, metres (default 0.001).
        tool:
          type: string
          description: Instrument to place.
      additionalProperties: false
    PlacementResponse:
      allOf:
      - $ref: '#/components/schemas/PlanDoc'
        description: The plan.
      - type: object
        required:
        - id
        - rover
        - sol
        - tool
        - status
        - iteration
        - arm_model_version
        - history
        - verifications
        - created_at
        - updated_at
        properties:
          arm_model_version:
            type: integer
            format: int64
            description: Arm-model version used.
          created_at:
            type: string
            description: RFC 3339.
          history:
            type: array
            items:
              $ref: '#/components/schemas/EventDto'
            description: Status history, oldest first.
          id:
            type: integer
            format: int64
            description: Placement id.
          iteration:
            type: integer
            format: int64
            description: 1 for a first plan.
          previous_placement_id:
            type:
            - integer
            - 'null'
            format: int64
            description: The plan this one follows.
          rover:
            type: string
            description: Rover name.
          sol:
            type: integer
            format: int64
            description: Sol planned.
          status:
            type: string
            description: |-
              `proposed`, `approved`, `uplinked`, `verified`, `needs_iteration`, `rejected` or
              `superseded`.
          tool:
            type: string
            description: Tool.
          updated_at:
            type: string
            description: RFC 3339.
          verifications:
            type: array
            items:
              $ref: '#/components/schemas/VerificationSummary'
            description: Verifications, oldest first.
      description: A placement.
    PlanDoc:
      type: object
      description: The immutable part of a placement (stored as it was computed).
      required:
      - target
      - corrected_target
      - correction
      - joints_rad
      - uncorrected_joints_rad
      - joint_change_rad
      - branch
      - position_residual_m
      - pointing_residual_rad
      - tolerance_m
      - warnings
      properties:
        branch:
          type: string
          description: Configuration branch.
        corrected_target:
          $ref: '#/components/schemas/TargetPose'
          description: The target to command.
        correction:
          $ref: '#/components/schemas/CorrectionDto'
          description: The correction.
        joint_change_rad:
          type: array
          items:
            type: number
            format: double
          description: Corrected minus uncorrected, radians.
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joints for the corrected target, radians.
        pointing_residual_rad:
          type: number
          format: double
          description: IK pointing residual, radians.
        position_residual_m:
          type: number
          format: double
          description: IK position residual, metres.
        predicted_error_m:
          type:
          - number
          - 'null'
          format: double
          description: Predicted error of the reuse, metres (null without a locality model).
        target:
          $ref: '#/components/schemas/TargetPose'
          description: The designated target.
        target_pixels:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/TriangulatedTarget'
            description: Present when the target was given as pixels.
        tolerance_m:
          type: number
          format: double
          description: Accuracy required, metres.
        uncorrected_joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joints for the uncorrected target, radians.
        warnings:
          type: array
          items:
            $ref: '#/components/schemas/WarningDto'
          description: Warnings.
    ProblemDoc:
      type: object
      description: An RFC 9457 problem (extra members carry what was measured).
      required:
      - type
      - title
      - status
      - detail
      properties:
        detail:
          type: string
          description: This occurrence.
        status:
          type: integer
          format: int32
          description: HTTP status.
          minimum: 0
        title:
          type: string
          description: Short summary.
        type:
          type: string
          description: URI naming the problem kind, `urn:epec:problem:<slug>`.
    ProjectRequest:
      type: object
      description: '`POST /v1/geometry/project`.'
      required:
      - camera
      - point_m
      properties:
        camera:
          $ref: '#/components/schemas/CameraInput'
          description: The camera.
        point_m:
          type: array
          items:
            type: number
            format: double
          description: Rover-frame point, metres.
      additionalProperties: false
    ProjectResponse:
      type: object
      description: Projection result.
      required:
      - pixel
      - range_m
      - jacobian_px_per_m
      - in_image
      properties:
        in_image:
          type: boolean
          description: Whether the pixel is on the image.
        jacobian_px_per_m:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: d(pixel)/d(point), pixels per metre.
        pixel:
          type: array
          items:
            type: number
            format: double
          description: '`(sample, line)`.'
        range_m:
          type: number
          format: double
          description: Distance along A, metres.
    Ready:
      type: object
      description: '`GET /readyz`.'
      required:
      - status
      - rovers
      properties:
        rovers:
          type: integer
          format: int64
          description: Rovers in the database (read with a real query).
        status:
          type: string
          description: '`ready`.'
    RoverDetail:
      type: object
      description: '`GET /v1/rovers/{rover}`.'
      required:
      - name
      - display_name
      - notes
      - arm_model
      - stereo_pairs
      - created_at
      properties:
        arm_model:
          $ref: '#/components/schemas/ArmModelVersion'
          description: Current arm model.
        created_at:
          type: string
          description: RFC 3339.
        display_name:
          type: string
          description: Human name.
        name:
          type: string
          description: Short name.
        notes:
          type: string
          description: Provenance notes.
        stereo_pairs:
          type: array
          items:
            $ref: '#/components/schemas/StereoPairVersion'
          description: Current stereo pairs.
    RoverList:
      type: object
      description: '`GET /v1/rovers`.'
      required:
      - items
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/RoverSummary'
          description: The rovers.
    RoverSummary:
      type: object
      description: A rover in a listing.
      required:
      - name
      - display_name
      - notes
      - arm_model_version
      - stereo_pairs
      - created_at
      properties:
        arm_model_version:
          type: integer
          format: int64
          description: Current arm-model version.
        created_at:
          type: string
          description: RFC 3339.
        display_name:
          type: string
          description: Human name.
        name:
          type: string
          description: Short name.
        notes:
          type: string
          description: Provenance notes.
        stereo_pairs:
          type: array
          items:
            $ref: '#/components/schemas/VersionRef'
          description: Current stereo-pair versions.
    SourceDto:
      type: object
      description: One vector that contributed to a correction.
      required:
      - correction_id
      - distance_m
      - sol
      - weight
      properties:
        correction_id:
          type: integer
          format: int64
          description: Correction id.
        distance_m:
          type: number
          format: double
          description: Distance from the target, metres.
        sol:
          type: integer
          format: int64
          description: Its sol.
        weight:
          type: number
          format: double
          description: Weight in the blend.
    StereoPairInput:
      type: object
      description: A stereo pair to register (a new version when the name exists).
      required:
      - name
      - left
      - right
      properties:
        expected_current_version:
          type:
          - integer
          - 'null'
          format: int64
          description: Refuse with 409 unless the pair's current version is this (0 for a new name).
        left:
          $ref: '#/components/schemas/CameraInput'
          description: Left eye.
        name:
          type: string
          description: Pair name, e.g. `front_hazcam`.
        notes:
          type: string
          description: Provenance notes (say here when an eye is a stand-in).
        right:
          $ref: '#/components/schemas/CameraInput'
          description: Right eye.
      additionalProperties: false
    StereoPairVersion:
      type: object
      description: A stereo-pair version.
      required:
      - name
      - version
      - left_model
      - right_model
      - notes
      - created_at
      properties:
        created_at:
          type: string
          description: RFC 3339.
        left_model:
          type: string
          description: Left eye, JPL text.
        name:
          type: string
          description: Pair name.
        notes:
          type: string
          description: Provenance notes.
        right_model:
          type: string
          description: Right eye, JPL text.
        version:
          type: integer
          format: int64
          description: Version number.
    TargetInput:
      oneOf:
      - $ref: '#/components/schemas/TargetPose'
        description: Position and pointing.
      - $ref: '#/components/schemas/PixelTarget'
        description: Stereo pixels and pointing.
      description: 'A placement target: a pose, or stereo pixels plus pointing.'
    TargetPose:
      type: object
      description: |-
        A tool pose target: position plus pointing of the tool's z-axis (MER's azimuth and
        elevation; rover frame, z down, so positive elevation points down).
      required:
      - position_m
      - azimuth_rad
      - elevation_rad
      properties:
        azimuth_rad:
          type: number
          format: double
          description: Azimuth of the tool z-axis, radians.
        elevation_rad:
          type: number
          format: double
          description: Elevation of the tool z-axis, radians.
        position_m:
          type: array
          items:
            type: number
            format: double
          description: Tool point in the rover frame, metres.
      additionalProperties: false
    TokenInfoDto:
      type: object
      description: A token as listed (never its secret).
      required:
      - name
      - roles
      - created_at
      properties:
        created_at:
          type: string
          description: RFC 3339.
        name:
          type: string
          description: Name.
        revoked_at:
          type:
          - string
          - 'null'
          description: RFC 3339, when revoked.
        roles:
          type: array
          items:
            type: string
          description: Roles.
    TokenList:
      type: object
      description: '`GET /v1/tokens`.'
      required:
      - items
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/TokenInfoDto'
          description: Every token, by name.
    TokenRequest:
      type: object
      description: '`POST /v1/tokens`.'
      required:
      - name
      - roles
      properties:
        name:
          type: string
          description: |-
            Unique name, the actor of everything done with the token: 1–64 letters, digits,
            `.`, `_`, `@`, `-`.
          maxLength: 64
          minLength: 1
          pattern: ^[A-Za-z0-9._@-]{1,64}$
        roles:
          type: array
          items:
            type: string
          description: 'Its roles: viewer, planner, reviewer, operator, admin.'
          maxItems: 5
          minItems: 1
      additionalProperties: false
    TransitionRequest:
      type: object
      description: '`POST /v1/placements/{id}/approve | reject | uplink`.'
      required:
      - sol
      - comment
      properties:
        actor:
          type:
          - string
          - 'null'
          description: Who (or the `X-Epec-Actor` header); required.
        comment:
          type: string
          description: Why.
        sol:
          type: integer
          format: int64
          description: Sol of the decision.
      additionalProperties: false
    TriangulateRequest:
      type: object
      description: '`POST /v1/geometry/triangulate`.'
      required:
      - left
      - right
      - left_pixel
      - right_pixel
      properties:
        left:
          $ref: '#/components/schemas/CameraInput'
          description: Left camera.
        left_pixel:
          type: array
          items:
            type: number
            format: double
          description: Left pixel.
        min_convergence_rad:
          type:
          - number
          - 'null'
          format: double
          description: Minimum convergence angle, radians (default 0.005).
        right:
          $ref: '#/components/schemas/CameraInput'
          description: Right camera.
        right_pixel:
          type: array
          items:
            type: number
            format: double
          description: Right pixel.
        sigma_px:
          type:
          - number
          - 'null'
          format: double
          description: Pixel σ for the covariance (default 0.5), in (0, 100].
          maximum: 100
          exclusiveMinimum: 0
      additionalProperties: false
    TriangulateResponse:
      type: object
      description: A triangulated point.
      required:
      - point_m
      - ray_gap_m
      - convergence_angle_rad
      - range_m
      - covariance_m2
      properties:
        convergence_angle_rad:
          type: number
          format: double
          description: Angle between the rays, radians.
        covariance_m2:
          type: array
          items:
            type: array
            items:
              type: number
              format: double
          description: Position covariance for `sigma_px`, m².
        point_m:
          type: array
          items:
            type: number
            format: double
          description: Midpoint of closest approach, metres.
        range_m:
          type: array
          items:
            type: number
            format: double
          description: Distance along each ray, metres.
        ray_gap_m:
          type: number
          format: double
          description: Ray gap, metres.
    TriangulatedTarget:
      type: object
      description: A target given as pixels, with its triangulation.
      required:
      - pixels
      - stereo_pair_version
      - ray_gap_m
      properties:
        pixels:
          $ref: '#/components/schemas/PixelTarget'
          description: What was sent.
        ray_gap_m:
          type: number
          format: double
          description: Ray gap, metres.
        stereo_pair_version:
          type: integer
          format: int64
          description: Stereo-pair version used.
    UnprojectRequest:
      type: object
      description: '`POST /v1/geometry/unproject`.'
      required:
      - camera
      - pixel
      properties:
        camera:
          $ref: '#/components/schemas/CameraInput'
          description: The camera.
        pixel:
          type: array
          items:
            type: number
            format: double
          description: '`(sample, line)`.'
      additionalProperties: false
    UnprojectResponse:
      type: object
      description: A ray.
      required:
      - origin_m
      - direction
      - in_image
      properties:
        direction:
          type: array
          items:
            type: number
            format: double
          description: Unit direction.
        in_image:
          type: boolean
          description: Whether the pixel is on the image.
        origin_m:
          type: array
          items:
            type: number
            format: double
          description: Origin, metres.
    VerificationRequest:
      type: object
      description: '`POST /v1/placements/{id}/verification`: the fiducial seen after the move.'
      required:
      - sol
      - fiducial
      - joints_rad
      - stereo_pair
      - left_pixel
      - right_pixel
      properties:
        actor:
          type:
          - string
          - 'null'
          description: Who (or the `X-Epec-Actor` header); required.
        comment:
          type:
          - string
          - 'null'
          description: Comment.
        fiducial:
          type: string
          description: Fiducial tool-frame name.
        joints_rad:
          type: array
          items:
            type: number
            format: double
          description: Joint angles reported after the move, radians.
        left_pixel:
          type: array
          items:
            type: number
            format: double
          description: Fiducial pixel, left image.
        right_pixel:
          type: array
          items:
            type: number
            format: double
          description: Fiducial pixel, right image.
        sol:
          type: integer
          format: int64
          description: Sol of the images.
        stereo_pair:
          type: string
          description: Stereo pair name.
        tolerance_m:
          type:
          - number
          - 'null'
          format: double
          description: Verified when the final error is within this, metres (default 0.001).
      additionalProperties: false
    VerificationResponse:
      type: object
      description: The outcome of a verification.
      required:
      - id
      - placement_id
      - final_error_m
      - status
      - tolerance_m
      - vision_tool_position_m
      - observation
      - warnings
      - joint_tracking_rad
      properties:
        final_error_m:
          type: number
          format: double
          description: '`|vision-estimated tool position − target|`, metres.'
        id:
          type: integer
          format: int64
          description: Verification id.
        joint_tracking_rad:
          type: array
          items:
            type: number
            format: double
          description: |-
            Reported minus uplinked joints, radians, each the short way round. A verification
            whose joints differ from the plan's by more than the service's tracking tolerance
            (default 0.01 rad) is refused with `joints-off-plan` and stores nothing.
        next_placement:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/PlacementResponse'
            description: The next iteration, proposed, for a miss.
        observation:
          $ref: '#/components/schemas/ObservationResponse'
          description: The verification's observation (its vector is stored).
        placement_id:
          type: integer
          format: int64
          description: Placement verified.
        status:
          type: string
          description: '`verified` or `needs_iteration`.'
        tolerance_m:
          type: number
          format: double
          description: Tolerance used, metres.
        vision_tool_position_m:
          type: array
          items:
            type: number
            format: double
          description: Where the cameras see the tool, metres.
        warnings:
          type: array
          items:
            $ref: '#/components/schemas/WarningDto'
          description: Warnings.
    VerificationSummary:
      type: object
      description: A verification summary in a placement.
      required:
      - id
      - sol
      - final_error_m
      - tolerance_m
      - status
      - observation_id
      properties:
        final_error_m:
          type: number
          format: double
          description: Final error, metres.
        id:
          type: integer
          format: int64
          description: Verification id.
        next_placement_id:
          type:
          - integer
          - 'null'
          format: int64
          description: The next iteration's placement.
        observation_id:
          type: integer
          format: int64
          description: Its observation.
        sol:
          type: integer
          format: int64
          description: Sol of the images.
        status:
          type: string
          description: '`verified` or `needs_iteration`.'
        tolerance_m:
          type: number
          format: double
          description: Tolerance, metres.
    VersionRef:
      type: object
      description: A model version reference.
      required:
      - name
      - version
      properties:
        name:
          type: string
          description: Name (stereo pairs) or `arm`.
        version:
          type: integer
          format: int64
          description: Version number.
    WarningDto:
      type: object
      description: A warning for reviewers.
      required:
      - code
      - message
      properties:
        code:
          type: string
          description: Stable code.
        message:
          type: string
          description: A sentence with the numbers.
tags:
- name: rovers
- name: observations
- name: placements
- name: geometry
- name: tokens
- name: service
