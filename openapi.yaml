components:
  schemas:
    ActorRequest:
      additionalProperties: false
      description: Who makes a proposal or approves one.
      properties:
        actor:
          description: Who (must be the token's name when given).
          type:
          - string
          - 'null'
      type: object
    Alert:
      description: An alert for operators.
      properties:
        cell:
          description: Cell key, or null for the workspace overall.
          format: int64
          type:
          - integer
          - 'null'
        component:
          description: |-
            `x`, `y` or `z` when the alert is on one component of the correction (a field
            that turns without growing), null when it is on the magnitude.
          type:
          - string
          - 'null'
        kind:
          allOf:
          - $ref: '#/components/schemas/AlertKind'
          description: '`level`, `trend` or `change`.'
        message:
          description: A sentence with the numbers.
          type: string
        sol:
          description: The sol it refers to (the last sol for a level or trend, the change's first sol).
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        threshold:
          description: The threshold, in `unit`.
          format: double
          type: number
        unit:
          allOf:
          - $ref: '#/components/schemas/AlertUnit'
          description: '`mm` or `mm_per_100_sols`.'
        value:
          description: The value that crossed, in `unit`.
          format: double
          type: number
      required:
      - kind
      - sol
      - value
      - threshold
      - unit
      - message
      type: object
    AlertKind:
      description: 'What a degradation alert is about: one of `level`, `trend`, `change`.'
      enum:
      - level
      - trend
      - change
      type: string
    AlertUnit:
      description: 'The unit of an alert''s value and threshold: one of `mm`, `mm_per_100_sols`.'
      enum:
      - mm
      - mm_per_100_sols
      type: string
    AppliedPolicy:
      description: 'The policy a plan''s correction came from (`iteration` for a plan that follows a verification): one of `nearest`, `idw`, `none`, `cached`, `iteration`.'
      enum:
      - nearest
      - idw
      - none
      - cached
      - iteration
      type: string
    AppliedWeighting:
      description: 'How a plan''s sources were weighed (`equal` for a cached correction''s members): one of `distance`, `inverse_covariance`, `equal`.'
      enum:
      - distance
      - inverse_covariance
      - equal
      type: string
    ArmModelRequest:
      additionalProperties: false
      description: '`POST /v1/rovers/{rover}/arm-models`.'
      properties:
        arm_model:
          description: An `epec-arm-model/1` document.
          type: object
        expected_current_version:
          description: Refuse with 409 unless the current version is this.
          format: int64
          type:
          - integer
          - 'null'
      required:
      - arm_model
      type: object
    ArmModelVersion:
      description: An arm-model version.
      properties:
        arm_model:
          description: The document.
          type: object
        created_at:
          description: RFC 3339.
          type: string
        version:
          description: Version number.
          format: int64
          type: integer
      required:
      - version
      - arm_model
      - created_at
      type: object
    AuditEntry:
      description: One audit row.
      properties:
        action:
          description: What was attempted.
          type: string
        at:
          description: RFC 3339, when answered.
          type: string
        count:
          description: |-
            How many requests the row stands for: refusals without a valid token are
            coalesced to one row per peer address, route and minute; 1 for every other row.
          format: int64
          type: integer
        detail:
          description: Problem type slug of a refusal or failure.
          type:
          - string
          - 'null'
        id:
          description: Row id (increasing).
          format: int64
          type: integer
        method:
          description: HTTP method.
          type: string
        outcome:
          allOf:
          - $ref: '#/components/schemas/AuditOutcome'
          description: '`ok`, `replayed`, `refused` or `failed`.'
        path:
          description: Request path.
          type: string
        principal:
          description: Token name; null when the request had no valid token.
          type:
          - string
          - 'null'
        request_id:
          description: Request id (`X-Request-Id`).
          type: string
        resource:
          description: What it was done to.
          type: string
        roles:
          description: The token's roles.
          items:
            type: string
          type: array
        status:
          description: HTTP status answered.
          format: int64
          type: integer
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
      - count
      type: object
    AuditOutcome:
      description: 'How a request ended: one of `ok`, `replayed`, `refused`, `failed`.'
      enum:
      - ok
      - replayed
      - refused
      - failed
      type: string
    AuditPage:
      description: '`GET /v1/audit`.'
      properties:
        items:
          description: Oldest first.
          items:
            $ref: '#/components/schemas/AuditEntry'
          type: array
        next_cursor:
          description: Cursor of the next page, if there may be one.
          type:
          - string
          - 'null'
      required:
      - items
      type: object
    CacheMember:
      additionalProperties: false
      description: One observation a cached correction averages.
      properties:
        correction_id:
          description: Its correction vector's id.
          format: int64
          type: integer
        observation_id:
          description: Observation id.
          format: int64
          type: integer
        sol:
          description: Its sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      required:
      - observation_id
      - correction_id
      - sol
      type: object
    CacheRequest:
      additionalProperties: false
      description: '`POST /v1/rovers/{rover}/cached-corrections`: which arm pose to cache.'
      properties:
        actor:
          description: Who (or the `X-Epec-Actor` header).
          type:
          - string
          - 'null'
        comment:
          description: Comment.
          type:
          - string
          - 'null'
        fiducial:
          description: The fiducial observed.
          type: string
        joint_tolerance_rad:
          description: |-
            Largest difference per joint between an observation's joints and `joints_rad`,
            radians (0 to 0.05; default 0.001).
          exclusiveMinimum: 0
          format: double
          maximum: 0.05
          type:
          - number
          - 'null'
        joints_rad:
          description: The arm pose, radians.
          items:
            format: double
            type: number
          type: array
        stereo_pair:
          description: Stereo pair name (its current version; only observations made with it are averaged).
          type: string
      required:
      - fiducial
      - stereo_pair
      - joints_rad
      type: object
    CachedCorrectionList:
      description: A page of cached corrections.
      properties:
        items:
          description: The page, by id.
          items:
            $ref: '#/components/schemas/CachedCorrectionResponse'
          type: array
        next_cursor:
          description: Cursor of the next page, when there is one.
          type:
          - string
          - 'null'
      required:
      - items
      type: object
    CachedCorrectionResponse:
      description: A cached correction.
      properties:
        actor:
          description: Who made it.
          type: string
        anchor_m:
          description: The mean seen position of the fiducial (its anchor), metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        arm_model_version:
          description: Arm-model version of every member.
          format: int64
          type: integer
        correction_m:
          description: Mean kinematic minus mean seen position, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        correction_norm_m:
          description: Its length, metres.
          format: double
          type: number
        count:
          description: How many observations it averages.
          format: int64
          type: integer
        created_at:
          description: RFC 3339.
          type: string
        detail:
          $ref: '#/components/schemas/CachedDetail'
          description: Members, spread, running spread and plateau.
        fiducial:
          description: The fiducial.
          type: string
        id:
          description: Id.
          format: int64
          type: integer
        kind:
          allOf:
          - $ref: '#/components/schemas/CachedKind'
          description: '`pose` (an SE(3) mean of full-pose sightings) or `position` (a mean of positions).'
        pose_correction:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/PoseCorrection'
            description: The correction between the mean kinematic and mean seen poses (kind `pose`).
        rover:
          description: Rover name.
          type: string
        sol:
          description: The last member's sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        stereo_pair:
          $ref: '#/components/schemas/VersionRef'
          description: Stereo pair and version of every member.
      required:
      - id
      - rover
      - fiducial
      - kind
      - count
      - sol
      - arm_model_version
      - stereo_pair
      - anchor_m
      - correction_m
      - correction_norm_m
      - detail
      - actor
      - created_at
      type: object
    CachedDetail:
      additionalProperties: false
      description: What a cached correction averaged and how spread it was (stored with it).
      properties:
        comment:
          description: The comment it was made with.
          type: string
        joint_tolerance_rad:
          description: Largest difference per joint a member had from `joints_rad`, radians.
          format: double
          type: number
        joints_rad:
          description: The arm pose asked for, radians.
          items:
            format: double
            type: number
          type: array
        kinematic_position_m:
          description: The mean kinematic position, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        members:
          description: The observations averaged, by id.
          items:
            $ref: '#/components/schemas/CacheMember'
          type: array
        note:
          description: |-
            Why a fiducial with corners was averaged by position only (some members were
            point sightings), when it was.
          type:
          - string
          - 'null'
        plateau_count:
          description: |-
            The plateau: the first count n (10 or more) whose spread stayed within 10 % of
            itself through 2n members. It depends on the first 2n members only, so more members
            do not move it (null until 2n members confirm one, or while the spread keeps
            changing).
          minimum: 0
          type:
          - integer
          - 'null'
        recommended_count:
          description: |-
            Twice the plateau count: how many Ranger's rule would collect, at most the members
            there are (null without a plateau).
          minimum: 0
          type:
          - integer
          - 'null'
        running_spread_m:
          description: The spread of the first n members, n = 2, 3, …, metres.
          items:
            format: double
            type: number
          type: array
        spread_m:
          description: Sample standard deviation of the seen positions about their mean, metres.
          format: double
          type: number
        spread_rad:
          description: The same of the seen rotations, radians (null for a position cache).
          format: double
          type:
          - number
          - 'null'
        standard_error_m:
          description: Standard error of the mean position, `spread_m / √count`, metres.
          format: double
          type: number
      required:
      - joints_rad
      - joint_tolerance_rad
      - members
      - kinematic_position_m
      - spread_m
      - standard_error_m
      - running_spread_m
      - comment
      type: object
    CachedKind:
      description: 'A cached correction''s mean: SE(3) over full-pose sightings, or of positions: one of `pose`, `position`.'
      enum:
      - pose
      - position
      type: string
    CameraInput:
      description: |-
        A camera model: JPL text (as in a `.cahvore` file), a PDS image label (its
        `GEOMETRIC_CAMERA_MODEL` is read), or JSON vectors.
      oneOf:
      - description: The JPL camera-model file text.
        type: string
      - $ref: '#/components/schemas/CameraVectors'
        description: JSON vectors.
    CameraModelKind:
      description: 'A camera model''s kind: one of `cahv`, `cahvor`, `cahvore`.'
      enum:
      - cahv
      - cahvor
      - cahvore
      type: string
    CameraVectors:
      additionalProperties: false
      description: A camera model as JSON vectors.
      properties:
        a:
          description: Unit optical axis.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        c:
          description: Centre, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        cahvore_type:
          description: CAHVORE type 1 (perspective), 2 (fisheye) or 3 (general).
          format: int32
          minimum: 0
          type:
          - integer
          - 'null'
        dimensions_px:
          description: Image size `[width, height]`, pixels.
          items:
            format: int32
            minimum: 0
            type: integer
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        e:
          description: Entrance-pupil terms (CAHVORE).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        h:
          description: Horizontal vector, pixels.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        kind:
          allOf:
          - $ref: '#/components/schemas/CameraModelKind'
          description: '`cahv`, `cahvor` or `cahvore`.'
        linearity:
          description: CAHVORE linearity (type 3 only; 1 for type 1, 0 for type 2).
          format: double
          type:
          - number
          - 'null'
        o:
          description: Unit distortion axis (CAHVOR, CAHVORE).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        r:
          description: Radial distortion (CAHVOR, CAHVORE).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        v:
          description: Vertical vector, pixels.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
      required:
      - kind
      - c
      - a
      - h
      - v
      type: object
    Cell:
      allOf:
      - $ref: '#/components/schemas/Group'
        description: Its statistics.
      - properties:
          centre_m:
            description: Centre of the cell, metres.
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          key:
            description: Cell key (the store's 5 cm key when `cell_m` is 0.05).
            format: int64
            type: integer
        required:
        - key
        - centre_m
        type: object
      description: One workspace cell.
    Change:
      description: The change found in a series of per-sol medians (the magnitude, or a component), if any.
      properties:
        candidates:
          description: Splits tried.
          minimum: 0
          type: integer
        kind:
          anyOf:
          - $ref: '#/components/schemas/ChangeKind'
          - type: 'null'
          description: '`step` (the level jumps) or `slope` (the trend bends), null without a change.'
        p_value:
          description: |-
            The best split's p-value against a straight line, multiplied by the number of
            splits tried (Bonferroni; 1 at most). Null when too few sols were there to test.
            A change is detected when this p-value passes the Benjamini–Hochberg step-up over
            every change test of the report at `multiple_testing.change_fdr`.
          format: double
          type:
          - number
          - 'null'
        shift_mm:
          description: 'Size of the shift, mm: the step, or the bend''s rise by the last sol.'
          format: double
          type:
          - number
          - 'null'
        slope_after_mm_per_100_sols:
          description: Slope after the change, mm per 100 sols.
          format: double
          type:
          - number
          - 'null'
        sol:
          description: 'First sol of the change (null: none detected).'
          format: int64
          maximum: 1000000
          minimum: 0
          type:
          - integer
          - 'null'
      required:
      - candidates
      type: object
    ChangeKind:
      description: 'A change of the field: the level jumps (`step`) or the trend bends (`slope`): one of `step`, `slope`.'
      enum:
      - step
      - slope
      type: string
    Combination:
      description: A combination of parameters the sightings cannot separate.
      properties:
        parameters:
          description: The parameters involved (|loading| ≥ 0.2), largest first.
          items:
            $ref: '#/components/schemas/Loading'
          type: array
        singular_value:
          description: |-
            Singular value of the data Jacobian along it, in prior-σ units (below 1: the data
            know less of it than the prior does).
          format: double
          type: number
      required:
      - singular_value
      - parameters
      type: object
    CornerPixelsInput:
      additionalProperties: false
      description: One corner of a fiducial in both images.
      properties:
        left_pixel:
          description: The corner in the left image `(sample, line)`.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        right_pixel:
          description: The corner in the right image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
      required:
      - left_pixel
      - right_pixel
      type: object
    CornerResult:
      additionalProperties: false
      description: One corner of a full-pose observation.
      properties:
        fit_reprojection_px:
          description: |-
            Distance from the fitted corner's projection to the sent pixel, left and right,
            pixels.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        fit_residual_m:
          description: Distance from the fitted layout's corner to the triangulated one, metres.
          format: double
          type: number
        left_pixel:
          description: The corner in the left image, as sent.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        ray_gap_m:
          description: Gap between its two rays, metres.
          format: double
          type: number
        right_pixel:
          description: The corner in the right image, as sent.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        stereo_position_m:
          description: Where stereo puts the corner, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
      required:
      - left_pixel
      - right_pixel
      - stereo_position_m
      - ray_gap_m
      - fit_residual_m
      - fit_reprojection_px
      type: object
    Correction:
      description: The correction a plan applies.
      properties:
        cached_correction_id:
          description: The cached correction applied (policy `cached`; its members are the sources).
          format: int64
          type:
          - integer
          - 'null'
        gravity_rover:
          description: The rover's gravity direction the plan was made for (null when not given).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        max_distance_m:
          description: Reuse radius, metres.
          format: double
          type:
          - number
          - 'null'
        max_gravity_angle_rad:
          description: 'The attitude filter applied, radians (null: none).'
          format: double
          type:
          - number
          - 'null'
        nearest_distance_m:
          description: Distance to the nearest applicable vector, metres.
          format: double
          type:
          - number
          - 'null'
        policy:
          allOf:
          - $ref: '#/components/schemas/AppliedPolicy'
          description: |-
            `nearest`, `idw`, `none`, `cached`, or `iteration` for a plan that follows a
            verification.
        sources:
          description: The vectors used, nearest first.
          items:
            $ref: '#/components/schemas/Source'
          type: array
        vector_m:
          description: Added to the target position, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        weighting:
          anyOf:
          - $ref: '#/components/schemas/AppliedWeighting'
          - type: 'null'
          description: |-
            How the sources were weighed: `distance`, `inverse_covariance` (`idw` with
            `idw_weighting` `inverse_covariance`, when every source has a covariance) or
            `equal` (a cached correction's members); absent in older plans.
      required:
      - vector_m
      - policy
      - sources
      type: object
    CorrectionItem:
      description: A correction vector in the history.
      properties:
        accepted:
          description: Whether it may be applied.
          type: boolean
        arm_model_version:
          description: Arm-model version it was computed with.
          format: int64
          type: integer
        cell_key:
          description: 5 cm workspace-cell key.
          format: int64
          type: integer
        correction_m:
          description: '`p_kin − p_vis`, metres.'
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        correction_norm_m:
          description: Its length, metres.
          format: double
          type: number
        covariance_m2:
          description: |-
            Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
            from the arm model's joint-reading σ; null for vectors stored before covariances
            were kept).
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        created_at:
          description: RFC 3339.
          type: string
        distance_m:
          description: Distance from `near`, metres (with `near` only).
          format: double
          type:
          - number
          - 'null'
        gravity_rover:
          description: |-
            Gravity direction in the rover frame when its images were taken (null when not
            given).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        id:
          description: Correction id.
          format: int64
          type: integer
        location_m:
          description: Anchor (`p_vis`), metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        observation_id:
          description: Source observation.
          format: int64
          type: integer
        pose_correction:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/PoseCorrection'
            description: 'For a full-pose vector: its pose correction (null for a point vector).'
        sigma_m:
          description: Standard deviations along the covariance's principal axes, largest first, m.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        sol:
          description: Sol of its observation.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        stereo_pair:
          $ref: '#/components/schemas/VersionRef'
          description: Stereo pair and version.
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
      type: object
    CorrectionPage:
      description: A page of correction history.
      properties:
        items:
          description: The vectors, by id.
          items:
            $ref: '#/components/schemas/CorrectionItem'
          type: array
        next_cursor:
          description: Pass as `cursor` for the next page; null on the last.
          type:
          - string
          - 'null'
      required:
      - items
      type: object
    CreateRoverRequest:
      additionalProperties: false
      description: '`POST /v1/rovers`.'
      properties:
        arm_model:
          description: An `epec-arm-model/1` document.
          type: object
        display_name:
          description: Human name.
          type: string
        name:
          description: Unique short name (lowercase letters, digits, `-` and `_`).
          pattern: ^[a-z0-9][a-z0-9_-]{0,63}$
          type: string
        notes:
          description: Provenance notes.
          type: string
        stereo_pairs:
          description: Its stereo pairs.
          items:
            $ref: '#/components/schemas/StereoPairInput'
          type: array
      required:
      - name
      - arm_model
      type: object
    DegradationResponse:
      description: A degradation report.
      properties:
        all_versions:
          description: Whether every model version was read (else only the current ones).
          type: boolean
        cells:
          description: Each cell holding vectors, by key.
          items:
            $ref: '#/components/schemas/Cell'
          type: array
        multiple_testing:
          $ref: '#/components/schemas/MultipleTesting'
          description: |-
            How the alerts are held to a false-alarm rate across the cells and series (always
            over the whole report, also when `cell` shows one cell).
        overall:
          $ref: '#/components/schemas/Group'
          description: The whole workspace.
        rover:
          description: Rover name.
          type: string
        settings:
          $ref: '#/components/schemas/ReportSettings'
          description: Settings used.
        sol_max:
          description: Sol range asked for.
          format: int64
          type:
          - integer
          - 'null'
        sol_min:
          description: Sol range asked for.
          format: int64
          type:
          - integer
          - 'null'
        tool:
          description: The fiducial filter, if any.
          type:
          - string
          - 'null'
        versions:
          $ref: '#/components/schemas/Versions'
          description: The versions of the vectors read.
      required:
      - rover
      - all_versions
      - versions
      - settings
      - multiple_testing
      - overall
      - cells
      type: object
    DetectionQuality:
      description: How good one detection is.
      properties:
        background_dn:
          description: The background, DN.
          format: double
          type: number
        contrast_dn:
          description: |-
            The ring's level above its background, DN (negative for a dark ring); for a tag,
            its white level above its black.
          format: double
          type: number
        edge_sigma_px:
          description: 'The edge''s width σ (blur and pixel footprint), pixels: its sharpness.'
          format: double
          type: number
        fit_residual_px:
          description: The fit's residual as an edge displacement, pixels.
          format: double
          type: number
        iterations:
          description: Iterations of the fit.
          minimum: 0
          type: integer
        michelson_contrast:
          description: Michelson contrast against the surround, 0 to 1.
          format: double
          type: number
        noise_dn:
          description: The image's noise in the window, DN.
          format: double
          type: number
        residual_rms_dn:
          description: Root mean square of what the fit left, DN.
          format: double
          type: number
        saturated:
          description: |-
            True when any pixel on the fiducial is saturated: the observation is rejected
            (`saturated`).
          type: boolean
        saturated_pixels:
          description: Saturated pixels on the fiducial.
          minimum: 0
          type: integer
        saturation_fraction:
          description: Their share of the fiducial's pixels.
          format: double
          type: number
        score:
          description: Correlation of the fitted image with the pixels, −1 to 1.
          format: double
          type: number
      required:
      - contrast_dn
      - michelson_contrast
      - background_dn
      - noise_dn
      - residual_rms_dn
      - fit_residual_px
      - edge_sigma_px
      - score
      - saturated_pixels
      - saturation_fraction
      - saturated
      - iterations
      type: object
    DetectionWindow:
      description: The pixels searched in one image.
      properties:
        bound_m:
          description: |-
            How far from its kinematic position the fiducial may be, metres: the a-priori arm
            error plus 3σ of the joints' reading.
          format: double
          type: number
        max_px:
          description: Last `(sample, line)` searched.
          items:
            format: int64
            type: integer
          maxItems: 2
          minItems: 2
          type: array
        min_px:
          description: First `(sample, line)` searched (pixel centres; the first pixel's centre is (0, 0)).
          items:
            format: int64
            type: integer
          maxItems: 2
          minItems: 2
          type: array
        search_radius_px:
          description: How far from the predicted pixel the fiducial's centre may be, pixels.
          format: double
          type: number
      required:
      - min_px
      - max_px
      - search_radius_px
      - bound_m
      type: object
    Detections:
      description: Both eyes' detections.
      properties:
        left:
          $ref: '#/components/schemas/EyeDetectionResult'
          description: Left eye.
        right:
          $ref: '#/components/schemas/EyeDetectionResult'
          description: Right eye.
      required:
      - left
      - right
      type: object
    Detector:
      additionalProperties: false
      description: What the fiducial detector reported of one detection (every field optional).
      properties:
        contrast:
          description: Michelson contrast of the fiducial against its surround, 0 to 1 (kept and shown).
          format: double
          maximum: 1
          minimum: 0
          type:
          - number
          - 'null'
        edge_sigma_px:
          description: |-
            The fiducial edge's width σ (blur and pixel footprint), pixels: its sharpness
            (kept and shown).
          format: double
          type:
          - number
          - 'null'
        fit_residual_px:
          description: What the detector's fit left, as an edge displacement, pixels (kept and shown).
          format: double
          type:
          - number
          - 'null'
        saturation_fraction:
          description: |-
            Share of the fiducial's pixels that were saturated, 0 to 1; above 0 the vector is
            rejected (`saturated`).
          format: double
          maximum: 1
          minimum: 0
          type:
          - number
          - 'null'
        score:
          description: The detector's own score, on its own scale (kept and shown).
          format: double
          type:
          - number
          - 'null'
      type: object
    Diagnosis:
      description: The field-shape diagnosis.
      properties:
        shares:
          description: Shares by group, largest first.
          items:
            $ref: '#/components/schemas/Share'
          type: array
        summary:
          description: In words, for an operator.
          type: string
      required:
      - summary
      - shares
      type: object
    Event:
      description: One status change.
      properties:
        actor:
          description: Who.
          type: string
        at:
          description: RFC 3339.
          type: string
        comment:
          description: Why.
          type: string
        content_sha256:
          description: |-
            SHA-256 of the uplink product this approval froze or this uplink sent (null for
            the other steps).
          type:
          - string
          - 'null'
        from_status:
          anyOf:
          - $ref: '#/components/schemas/PlacementStatus'
          - type: 'null'
          description: Before (null at creation).
        sol:
          description: Sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        to_status:
          allOf:
          - $ref: '#/components/schemas/PlacementStatus'
          description: After.
      required:
      - to_status
      - actor
      - sol
      - comment
      - at
      type: object
    EyeDetectionResult:
      description: The fiducial found in one image.
      properties:
        corners:
          description: |-
            An AprilTag's four corners `(sample, line)`, the black border's outer corners in
            the arm model's corner layout; absent for a ring.
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        pixel:
          description: |-
            The fiducial's centre pixel `(sample, line)` (the ring's, or the tag's), fitted
            through the camera model.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        pixel_sigma_px:
          description: σ of the pixel (of a tag's worst corner) along its worst axis, pixels.
          format: double
          type: number
        predicted_pixel:
          description: Where the arm's pose projects, `(sample, line)`.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        product_id:
          description: The product (its `PRODUCT_ID`, or the file's name).
          type: string
        quality:
          $ref: '#/components/schemas/DetectionQuality'
          description: Quality figures.
        tag:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/TagReading'
            description: What an AprilTag's data cells read as; absent for a ring.
        window:
          $ref: '#/components/schemas/DetectionWindow'
          description: The window searched.
      required:
      - product_id
      - pixel
      - pixel_sigma_px
      - predicted_pixel
      - window
      - quality
      type: object
    FkRequest:
      additionalProperties: false
      description: 'The arm for `fk` and `ik`: a registered rover''s current model, or a model document. Exactly one of `rover` and `arm_model`.'
      oneOf:
      - not:
          required:
          - arm_model
        required:
        - rover
      - not:
          required:
          - rover
        required:
        - arm_model
      properties:
        arm_model:
          description: Or an `epec-arm-model/1` document.
          type: object
        joints_rad:
          description: Joint angles, radians.
          items:
            format: double
            type: number
          type: array
        rover:
          description: Rover name (its current arm model).
          type: string
        tool:
          description: Tool name.
          type: string
      required:
      - tool
      - joints_rad
      type: object
    FkResponse:
      description: A tool pose.
      properties:
        azimuth_rad:
          description: Azimuth, radians.
          format: double
          type: number
        elevation_rad:
          description: Elevation, radians.
          format: double
          type: number
        position_m:
          description: Tool point, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        rotation:
          description: 3×3, row-major
          items:
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          maxItems: 3
          minItems: 3
          type: array
      required:
      - position_m
      - rotation
      - azimuth_rad
      - elevation_rad
      type: object
    Flag:
      description: A quality flag.
      properties:
        code:
          description: Stable code.
          type: string
        message:
          description: A sentence with the numbers.
          type: string
        rejects:
          description: True when the flag keeps the vector from being applied.
          type: boolean
      required:
      - code
      - message
      - rejects
      type: object
    FoldFailure:
      description: A sol the leave-one-sol-out check could not predict.
      properties:
        reason:
          description: Why its sightings could not be predicted from the others.
          type: string
        sol:
          description: The sol held out.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      required:
      - sol
      - reason
      type: object
    Group:
      description: The statistics of one group of vectors (a cell or the whole workspace).
      properties:
        alerts:
          description: Alerts.
          items:
            $ref: '#/components/schemas/Alert'
          type: array
        change:
          $ref: '#/components/schemas/Change'
          description: Change in the median magnitude.
        component_changes:
          description: Changes in the median components x, y, z.
          items:
            $ref: '#/components/schemas/Change'
          maxItems: 3
          minItems: 3
          type: array
        component_trends:
          description: Trends of the median components x, y, z.
          items:
            $ref: '#/components/schemas/Trend'
          maxItems: 3
          minItems: 3
          type: array
        per_sol:
          description: Per-sol medians, by sol.
          items:
            $ref: '#/components/schemas/SolMedian'
          type: array
        recent_level_mm:
          description: |-
            Median of the per-sol median magnitudes over the last `recent_sols` sols (every
            sol weighs the same), mm (null without vectors).
          format: double
          type:
          - number
          - 'null'
        series:
          description: Every vector (with `series=true` only).
          items:
            $ref: '#/components/schemas/SeriesPoint'
          type:
          - array
          - 'null'
        sol_range:
          description: First and last sol (null without vectors).
          items:
            format: int64
            type: integer
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        trend:
          $ref: '#/components/schemas/Trend'
          description: Trend of the median magnitude.
        vectors:
          description: Vectors.
          minimum: 0
          type: integer
      required:
      - vectors
      - per_sol
      - trend
      - component_trends
      - change
      - component_changes
      - alerts
      type: object
    Health:
      description: '`GET /healthz`.'
      properties:
        status:
          description: '`ok`.'
          type: string
        version:
          description: Crate version.
          type: string
      required:
      - status
      - version
      type: object
    HistoryFormat:
      description: 'A history answer''s format (default `json`, one page; `csv` and `jsonl` export the whole filtered history): one of `json`, `csv`, `jsonl`.'
      enum:
      - json
      - csv
      - jsonl
      type: string
    IdentificationList:
      description: A page of identifications.
      properties:
        items:
          description: By id.
          items:
            $ref: '#/components/schemas/IdentificationResponse'
          type: array
        next_cursor:
          description: Cursor of the next page, if any.
          type:
          - string
          - 'null'
      required:
      - items
      type: object
    IdentificationRequest:
      additionalProperties: false
      description: Fit a rover's models to its stored sightings.
      properties:
        actor:
          description: Who asks (must be the token's name when given).
          type:
          - string
          - 'null'
        model:
          allOf:
          - $ref: '#/components/schemas/IdentifiedModel'
          description: |-
            `arm` (DH-Tune: DH parameters and base), `camera` (HIPS-like: both eyes' centre,
            rotation, image centre and scale) or `both`.
        prior_scale:
          description: 'Multiplies every prior σ (1: the EPEC paper''s Table 1 levels; 1e-3 to 1e6).'
          format: double
          type:
          - number
          - 'null'
        sol_max:
          description: 'Last sol (inclusive; none: to the last).'
          format: int64
          type:
          - integer
          - 'null'
        sol_min:
          description: 'First sol of the sightings (inclusive; none: from the first).'
          format: int64
          type:
          - integer
          - 'null'
        stereo_pair:
          description: The stereo pair whose sightings to use (default `front_hazcam`).
          type:
          - string
          - 'null'
      required:
      - model
      type: object
    IdentificationResponse:
      allOf:
      - $ref: '#/components/schemas/IdentificationResult'
        description: What the fit found.
      - properties:
          actor:
            description: Who asked.
            type: string
          arm_model_version:
            description: The arm-model version fitted (the nominal).
            format: int64
            type: integer
          created_at:
            description: RFC 3339.
            type: string
          id:
            description: Id.
            format: int64
            type: integer
          model:
            description: '`arm`, `camera` or `both`.'
            type: string
          observation_ids:
            description: The observations used.
            items:
              format: int64
              type: integer
            type: array
          prior_scale:
            description: Prior scale used.
            format: double
            type: number
          rover:
            description: Rover.
            type: string
          sol_max:
            description: Sol range asked for.
            format: int64
            type:
            - integer
            - 'null'
          sol_min:
            description: Sol range asked for.
            format: int64
            type:
            - integer
            - 'null'
          stereo_pair:
            $ref: '#/components/schemas/VersionRef'
            description: The stereo pair and version fitted.
        required:
        - id
        - rover
        - model
        - prior_scale
        - arm_model_version
        - stereo_pair
        - observation_ids
        - actor
        - created_at
        type: object
      description: An identification as stored.
    IdentificationResult:
      description: What an identification found (stored as it was computed).
      properties:
        chi2_per_dof:
          description: |-
            Whitened χ² per degree of freedom at the estimate (3N residuals less the
            effective number of parameters the data determine, p_eff = Σ s²/(1 + s²)).
          format: double
          type: number
        cross_validated_rms_m:
          description: |-
            Leave-one-sol-out RMS disagreement, metres, over the sightings of the sols that
            could be predicted (null with one sol, or when none could).
          format: double
          type:
          - number
          - 'null'
        cross_validation_failures:
          description: |-
            The sols the leave-one-sol-out check could not predict, each with its reason
            (empty for identifications stored before it was reported).
          items:
            $ref: '#/components/schemas/FoldFailure'
          type: array
        diagnosis:
          $ref: '#/components/schemas/Diagnosis'
          description: The field-shape diagnosis.
        explained_fraction:
          description: Fraction of the field's Σ|c|² the fit removes.
          format: double
          type: number
        iterations:
          description: Levenberg–Marquardt iterations.
          minimum: 0
          type: integer
        parameters:
          description: Every parameter fitted.
          items:
            $ref: '#/components/schemas/IdentifiedParameter'
          type: array
        proposed_arm_model:
          description: The adjusted arm model as an epec-arm-model/1 document (scopes arm and both).
          type:
          - object
          - 'null'
        proposed_cameras:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/ProposedCameras'
            description: The adjusted cameras as JPL model texts (scopes camera and both).
        residual_rms_after_m:
          description: RMS of the disagreement at the estimate, metres.
          format: double
          type: number
        residual_rms_before_m:
          description: RMS of the correction vectors at the nominal models, metres.
          format: double
          type: number
        sightings:
          description: Sightings used.
          minimum: 0
          type: integer
        sols:
          description: Distinct sols among them.
          minimum: 0
          type: integer
        unidentifiable:
          description: Combinations the data cannot separate, weakest first.
          items:
            $ref: '#/components/schemas/Combination'
          type: array
      required:
      - parameters
      - unidentifiable
      - residual_rms_before_m
      - residual_rms_after_m
      - chi2_per_dof
      - explained_fraction
      - diagnosis
      - sightings
      - sols
      - iterations
      type: object
    IdentifiedModel:
      description: 'Which model an identification fits: one of `arm`, `camera`, `both`.'
      enum:
      - arm
      - camera
      - both
      type: string
    IdentifiedParameter:
      description: One estimated model parameter of an identification.
      properties:
        delta:
          description: Estimated minus nominal, in `unit`.
          format: double
          type: number
        group:
          description: The diagnosis group it belongs to.
          type: string
        name:
          description: |-
            Stable name: `joint1.theta_offset_rad`, `joint1.d_m`, `joint1.a_m`,
            `joint1.alpha_rad`, … `base.translation_m.x`, `base.rotation_rad.z`, `left.c_m.x`,
            `left.rotation_rad.x`, `left.hc_px`, `left.vc_px`, `left.hs_px`, `left.vs_px`, and
            the same for `right`.
          type: string
        prior_sigma:
          description: The prior's σ toward nominal, in `unit`.
          format: double
          type: number
        standard_error:
          description: Standard error of `delta`, in `unit`.
          format: double
          type: number
        unit:
          allOf:
          - $ref: '#/components/schemas/ParameterUnit'
          description: '`m`, `rad` or `px`.'
      required:
      - name
      - delta
      - standard_error
      - unit
      - prior_sigma
      - group
      type: object
    IdwWeighting:
      description: 'How `idw` weighs its sources (default `distance`): one of `distance`, `inverse_covariance`.'
      enum:
      - distance
      - inverse_covariance
      type: string
    IkAllResponse:
      description: All IK solutions.
      properties:
        solutions:
          description: Distinct solutions within limits.
          items:
            $ref: '#/components/schemas/IkSolution'
          type: array
      required:
      - solutions
      type: object
    IkRequest:
      additionalProperties: false
      description: '`POST /v1/geometry/ik`. Exactly one of `rover` and `arm_model`.'
      oneOf:
      - not:
          required:
          - arm_model
        required:
        - rover
      - not:
          required:
          - rover
        required:
        - arm_model
      properties:
        all:
          description: 'List every solution (`{"solutions": [...]}`), nearest the seed (or zero) first.'
          type: boolean
        arm_model:
          description: Or an `epec-arm-model/1` document.
          type: object
        rover:
          description: Rover name (its current arm model).
          type: string
        seed_joints_rad:
          description: |-
            Keep this joint vector's branch and return the nearest solution (each angle at most
            100 rad in magnitude). With `all`, order the solutions by distance from it instead.
          items:
            format: double
            type: number
          type:
          - array
          - 'null'
        target:
          $ref: '#/components/schemas/TargetPose'
          description: Target.
        tool:
          description: Tool name.
          type: string
      required:
      - tool
      - target
      type: object
    IkSolution:
      description: An IK solution.
      properties:
        branch:
          description: Configuration branch.
          type: string
        joint_change_rad:
          description: Solution minus seed, radians (seeded solves).
          items:
            format: double
            type: number
          type:
          - array
          - 'null'
        joints_rad:
          description: Joint angles, radians.
          items:
            format: double
            type: number
          type: array
        pointing_residual_rad:
          description: Pointing residual, radians.
          format: double
          type: number
        position_residual_m:
          description: Position residual, metres.
          format: double
          type: number
      required:
      - joints_rad
      - position_residual_m
      - pointing_residual_rad
      - branch
      type: object
    ImageDetectionResponse:
      description: What `from-images` found, with `dry_run` (nothing stored) or from `epec detect`.
      properties:
        detections:
          $ref: '#/components/schemas/Detections'
          description: The detections.
        dry_run:
          description: 'True: nothing was stored.'
          type: boolean
        fiducial:
          description: The fiducial.
          type: string
        joints_rad:
          description: Joint angles, radians.
          items:
            format: double
            type: number
          type: array
        sol:
          description: Sol of the images.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        source_products:
          description: The products.
          items:
            type: string
          type: array
        stereo_pair:
          description: The stereo pair.
          type: string
      required:
      - dry_run
      - fiducial
      - sol
      - joints_rad
      - stereo_pair
      - source_products
      - detections
      type: object
    ImageObservationForm:
      description: The form of `POST /v1/rovers/{rover}/observations/from-images` (for the document).
      properties:
        arm_error_m:
          description: |-
            The a-priori arm error, metres, at most 0.2 (default: the arm model's
            `a_priori_error_m`, else 0.025).
          format: double
          type:
          - number
          - 'null'
        dry_run:
          description: '`true`: answer the detections (200) and store nothing.'
          type:
          - boolean
          - 'null'
        fiducial:
          description: The fiducial's tool-frame name (it must have an `appearance`).
          type: string
        joints_rad:
          description: Joint angles, radians, as a JSON array, for images without labels.
          type:
          - string
          - 'null'
        left:
          description: |-
            The left eye's product: a MER PDS3 `.IMG` with its label attached, an image with
            a detached label (`left_label`), or a PNG or TIFF (8 or 16 bit grey).
          format: binary
          type: string
        left_label:
          description: A detached PDS3 label for the left product.
          type:
          - string
          - 'null'
        right:
          description: The right eye's product.
          format: binary
          type: string
        right_label:
          description: A detached PDS3 label for the right product.
          type:
          - string
          - 'null'
        sol:
          description: Sol, for images without labels.
          format: int64
          maximum: 1000000
          minimum: 0
          type:
          - integer
          - 'null'
        stereo_pair:
          description: Stereo pair, for images without labels.
          type:
          - string
          - 'null'
      required:
      - left
      - right
      - fiducial
      type: object
    ImageObservationResponse:
      allOf:
      - $ref: '#/components/schemas/ObservationResponse'
        description: The stored observation, as `POST /observations` answers it.
      - properties:
          detections:
            $ref: '#/components/schemas/Detections'
            description: The detections.
        required:
        - detections
        type: object
      description: 'An observation made from images: the observation, and what was found in each eye.'
    IssuedToken:
      description: 'A token just made: `token` is shown this once and stored only as a hash.'
      properties:
        created_at:
          description: RFC 3339.
          type: string
        name:
          description: Name.
          type: string
        roles:
          description: Roles.
          items:
            $ref: '#/components/schemas/Role'
          type: array
        token:
          description: The bearer token.
          type: string
      required:
      - name
      - roles
      - token
      - created_at
      type: object
    LabelObservationRequest:
      additionalProperties: false
      description: |-
        `POST /v1/rovers/{rover}/observations/from-labels`: joints, sol and cameras from the two
        images' PDS labels, the fiducial's pixels from the operator.
      properties:
        fiducial:
          description: The tool frame that is the fiducial.
          type: string
        left_label:
          description: The left image's PDS3 label (ODL text).
          minLength: 1
          type: string
        left_pixel:
          description: The fiducial in the left image `(sample, line)`.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        right_label:
          description: The right image's PDS3 label.
          minLength: 1
          type: string
        right_pixel:
          description: The fiducial in the right image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
      required:
      - left_label
      - right_label
      - fiducial
      - left_pixel
      - right_pixel
      type: object
    Loading:
      description: A parameter's part in an unidentifiable combination.
      properties:
        loading:
          description: Its component of the unit direction, in prior-σ units.
          format: double
          type: number
        name:
          description: Parameter name.
          type: string
      required:
      - name
      - loading
      type: object
    LocalityVersions:
      description: 'The versions a locality plot covers: `current` or `all`.'
      enum:
      - current
      - all
      type: string
    Measurement:
      additionalProperties: false
      description: One measured pose.
      properties:
        position_m:
          description: Measured tool position, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        rotation:
          description: |-
            Measured orientation, a rotation matrix by rows (needed by waypoints with a
            rotation bound).
          items:
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
      required:
      - position_m
      type: object
    ModelProposalList:
      description: The proposals made from an identification.
      properties:
        items:
          description: One per model the identification adjusted.
          items:
            $ref: '#/components/schemas/ModelProposalResponse'
          type: array
      required:
      - items
      type: object
    ModelProposalResponse:
      description: A model version proposed from an identification.
      properties:
        approved_at:
          description: RFC 3339.
          type:
          - string
          - 'null'
        approved_by:
          description: Who approved it.
          type:
          - string
          - 'null'
        id:
          description: Id.
          format: int64
          type: integer
        identification_id:
          description: The identification it came from.
          format: int64
          type: integer
        kind:
          allOf:
          - $ref: '#/components/schemas/ProposalKind'
          description: '`arm_model` or `stereo_pair`.'
        model:
          description: |-
            The model: an epec-arm-model/1 document, or `{name, left, right, pixel_sigma_px}`
            with the cameras as JPL model texts.
          type: object
        proposed_at:
          description: RFC 3339.
          type: string
        proposed_by:
          description: Who proposed it.
          type: string
        rover:
          description: Rover.
          type: string
        status:
          allOf:
          - $ref: '#/components/schemas/ProposalStatus'
          description: '`proposed`, or `approved` once a second person approved it.'
        version:
          description: The version it became (current from its approval).
          format: int64
          type:
          - integer
          - 'null'
      required:
      - id
      - rover
      - identification_id
      - kind
      - status
      - model
      - proposed_by
      - proposed_at
      type: object
    MultipleTesting:
      description: How the report's many tests are held to a false-alarm rate.
      properties:
        change_fdr:
          description: False-discovery rate of the change alerts (the `change_alpha` setting).
          format: double
          type: number
        change_tests:
          description: Change tests in the family (4 per group with 8 sols or more).
          minimum: 0
          type: integer
        method:
          description: '`benjamini-hochberg`: the step-up over all tests of a kind.'
          type: string
        trend_fdr:
          description: False-discovery rate of the trend alerts.
          format: double
          type: number
        trend_tests:
          description: |-
            Trend tests in the family (4 per group with 3 sols or more: the magnitude and
            each component; the workspace and every cell).
          minimum: 0
          type: integer
      required:
      - method
      - trend_fdr
      - trend_tests
      - change_fdr
      - change_tests
      type: object
    ObservationBatchRequest:
      additionalProperties: false
      description: A batch of observations, stored all or nothing.
      properties:
        observations:
          description: The observations.
          items:
            $ref: '#/components/schemas/ObservationRequest'
          maxItems: 1000
          minItems: 1
          type: array
      required:
      - observations
      type: object
    ObservationBatchResponse:
      description: The response of a batch.
      properties:
        items:
          description: In request order.
          items:
            $ref: '#/components/schemas/ObservationResponse'
          type: array
      required:
      - items
      type: object
    ObservationPurpose:
      description: 'Why a sighting was made: one of `observation`, `verification`.'
      enum:
      - observation
      - verification
      type: string
    ObservationRequest:
      additionalProperties: false
      description: A fiducial observation from one sol's stereo images.
      properties:
        corners:
          description: |-
            For a fiducial with a corner layout in the arm model: each corner's pixels, in the
            layout's order (in place of `left_pixel` and `right_pixel`). The service
            triangulates each corner and fits the fiducial's pose.
          items:
            $ref: '#/components/schemas/CornerPixelsInput'
          maxItems: 64
          minItems: 1
          type:
          - array
          - 'null'
        detector:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/Detector'
            description: |-
              What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
              any saturated pixel in the fiducial rejects the vector (`saturated`).
        fiducial:
          description: Fiducial tool-frame name.
          type: string
        gravity_rover:
          description: |-
            The gravity direction in the rover frame when the images were taken (a unit
            vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
            tilt, so placements can prefer vectors measured at a similar attitude.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        joints_rad:
          description: Joint angles when the images were taken, radians.
          items:
            format: double
            type: number
          type: array
        left_pixel:
          description: |-
            Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
            fiducial (or a fiducial's origin). Give these or `corners`.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        right_pixel:
          description: Fiducial pixel, right image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        sol:
          description: Sol of the images.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        stereo_pair:
          description: Stereo pair name.
          type: string
        temperatures_c:
          additionalProperties:
            format: double
            type: number
          description: |-
            Joint temperatures when the images were taken, °C by name (at most 32; −273.15
            to 200 °C).
          maxProperties: 32
          propertyNames:
            type: string
          type:
          - object
          - 'null'
      required:
      - sol
      - fiducial
      - joints_rad
      - stereo_pair
      type: object
    ObservationResponse:
      description: A stored observation with what was computed from it.
      properties:
        accepted:
          description: Whether the vector may be applied.
          type: boolean
        arm_model_version:
          description: Arm-model version used.
          format: int64
          type: integer
        convergence_angle_rad:
          description: Angle between the rays, radians.
          format: double
          type: number
        corners:
          description: |-
            For a full-pose observation: each corner's pixels, triangulation and fit residual,
            in the layout's order (null for a point observation).
          items:
            $ref: '#/components/schemas/CornerResult'
          type:
          - array
          - 'null'
        correction_id:
          description: Id of the stored correction vector.
          format: int64
          type: integer
        correction_m:
          description: '`p_kin − p_vis`, metres.'
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        correction_norm_m:
          description: Its length, metres.
          format: double
          type: number
        covariance_m2:
          description: |-
            Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
            from the arm model's joint-reading σ; null for vectors stored before covariances
            were kept).
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        created_at:
          description: RFC 3339.
          type: string
        detector:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/Detector'
            description: What the fiducial detector reported, when given.
        fiducial:
          description: Fiducial.
          type: string
        fit_rms_residual_m:
          description: |-
            For a full-pose observation: root mean square of the corners' fit residuals,
            metres.
          format: double
          type:
          - number
          - 'null'
        flags:
          description: Quality flags.
          items:
            $ref: '#/components/schemas/Flag'
          type: array
        gravity_rover:
          description: The gravity direction in the rover frame at image time (null when not given).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        id:
          description: Observation id.
          format: int64
          type: integer
        joints_rad:
          description: Joint angles, radians.
          items:
            format: double
            type: number
          type: array
        kinematic_position_m:
          description: |-
            `p_kin`, metres (for a full-pose observation, of the fiducial's origin; likewise
            `p_vis` is the fitted origin, the ray gap, reprojection residuals and predicted σ
            the worst corner's, the convergence angle the narrowest, the ranges the corners'
            mean).
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        kinematic_rotation:
          description: 'For a full-pose observation: the fiducial''s rotation by kinematics, row-major.'
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        left_pixel:
          description: Left pixel (for a full-pose observation, the corners' mean pixel).
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        pose_correction:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/PoseCorrection'
            description: 'For a full-pose observation: the pose correction (null for a point observation).'
        predicted_sigma_m:
          description: Predicted stereo position σ along its worst axis for the pair's pixel σ, metres.
          format: double
          type: number
        purpose:
          allOf:
          - $ref: '#/components/schemas/ObservationPurpose'
          description: '`observation` or `verification`.'
        range_m:
          description: Distance along each ray, metres.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        ray_gap_m:
          description: Stereo ray gap, metres.
          format: double
          type: number
        reprojection_residual_px:
          description: Reprojection residual of `p_vis` in each eye, pixels.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        right_pixel:
          description: Right pixel (likewise).
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        rover:
          description: Rover name.
          type: string
        sigma_m:
          description: Standard deviations along the covariance's principal axes, largest first, m.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        sol:
          description: Sol of the images.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        source_products:
          description: The product ids of the labels it was read from (empty when typed in).
          items:
            type: string
          type: array
        stereo_pair:
          $ref: '#/components/schemas/VersionRef'
          description: Stereo pair and version used.
        stereo_position_m:
          description: '`p_vis` (the vector''s anchor), metres.'
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        stereo_rotation:
          description: 'For a full-pose observation: the fiducial''s rotation fitted to its corners.'
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        temperatures_c:
          additionalProperties:
            format: double
            type: number
          description: Joint temperatures at image time, °C by name (empty when not given).
          propertyNames:
            type: string
          type: object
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
      - source_products
      - temperatures_c
      type: object
    ParameterUnit:
      description: 'An identified parameter''s unit: one of `m`, `rad`, `px`.'
      enum:
      - m
      - rad
      - px
      type: string
    PixelTarget:
      additionalProperties: false
      description: |-
        A target designated by its stereo pixels (triangulated with the named pair's current
        version) plus pointing.
      properties:
        azimuth_rad:
          description: Azimuth of the tool z-axis, radians.
          format: double
          type: number
        elevation_rad:
          description: Elevation of the tool z-axis, radians.
          format: double
          type: number
        left_pixel:
          description: Target pixel in the left image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        right_pixel:
          description: Target pixel in the right image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        stereo_pair:
          description: Stereo pair name.
          type: string
      required:
      - stereo_pair
      - left_pixel
      - right_pixel
      - azimuth_rad
      - elevation_rad
      type: object
    PlacementPage:
      description: A page of a rover's placements, newest first.
      properties:
        items:
          description: The placements.
          items:
            $ref: '#/components/schemas/PlacementResponse'
          type: array
        next_cursor:
          description: Pass as `cursor` for the next (older) page; null on the last.
          type:
          - string
          - 'null'
      required:
      - items
      type: object
    PlacementRequest:
      additionalProperties: false
      description: '`POST /v1/rovers/{rover}/placements`.'
      properties:
        actor:
          description: Who proposes it (or the `X-Epec-Actor` header).
          type:
          - string
          - 'null'
        apply_pointing_correction:
          description: |-
            Also correct the pointing (azimuth and elevation) with a full-pose correction's
            rotation: the cached correction's with `policy` `cached`, else the nearest
            accepted full-pose vector within `max_distance_m`. Default false (EPEC's position
            correction only, pointing as designated).
          type:
          - boolean
          - 'null'
        cached_correction_id:
          description: |-
            With `policy` `cached`: the cached correction to apply (its mean vector, and its
            rotation when `apply_pointing_correction` is set).
          format: int64
          type:
          - integer
          - 'null'
        comment:
          description: Why.
          type:
          - string
          - 'null'
        gravity_rover:
          description: |-
            The rover's gravity direction in the rover frame now (a unit vector): each
            source's angle from it is reported.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        idw_weighting:
          anyOf:
          - $ref: '#/components/schemas/IdwWeighting'
          - type: 'null'
          description: |-
            With `policy` `idw`: `distance` (default, weights 1/d) or `inverse_covariance`
            (matrix weights Σ⁻¹/d, so each axis leans on the vectors that measured it best;
            distance weights when a source has no covariance).
        k:
          description: Neighbours for `idw` (default 4).
          minimum: 0
          type:
          - integer
          - 'null'
        max_distance_m:
          description: Reuse radius, metres (default 0.10).
          format: double
          type:
          - number
          - 'null'
        max_gravity_angle_rad:
          description: |-
            Use only vectors whose gravity direction is within this angle of `gravity_rover`,
            radians (0 to π; needs `gravity_rover`; vectors of unknown attitude are passed
            over).
          format: double
          maximum: 3.141592653589793
          minimum: 0
          type:
          - number
          - 'null'
        policy:
          anyOf:
          - $ref: '#/components/schemas/Policy'
          - type: 'null'
          description: '`nearest` (default), `idw`, `none`, or `cached` with `cached_correction_id`.'
        sol:
          description: Sol the plan is made on.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        supersedes:
          description: A proposed or approved placement this one replaces.
          format: int64
          type:
          - integer
          - 'null'
        target:
          $ref: '#/components/schemas/TargetInput'
          description: The designated target.
        tolerance_m:
          description: Accuracy the placement must reach, metres (default 0.001).
          format: double
          type:
          - number
          - 'null'
        tool:
          description: Instrument to place.
          type: string
      required:
      - sol
      - tool
      - target
      type: object
    PlacementResponse:
      allOf:
      - $ref: '#/components/schemas/Plan'
        description: The plan.
      - properties:
          arm_model_version:
            description: Arm-model version used.
            format: int64
            type: integer
          content_sha256:
            description: |-
              SHA-256 (hex) of the uplink product frozen at approval (null before approval):
              `GET /v1/placements/{id}/uplink-product` answers those bytes.
            type:
            - string
            - 'null'
          created_at:
            description: RFC 3339.
            type: string
          history:
            description: Status history, oldest first.
            items:
              $ref: '#/components/schemas/Event'
            type: array
          id:
            description: Placement id.
            format: int64
            type: integer
          iteration:
            description: 1 for a first plan.
            format: int64
            type: integer
          previous_placement_id:
            description: The plan this one follows.
            format: int64
            type:
            - integer
            - 'null'
          rover:
            description: Rover name.
            type: string
          sol:
            description: Sol planned.
            format: int64
            type: integer
          status:
            allOf:
            - $ref: '#/components/schemas/PlacementStatus'
            description: |-
              `proposed`, `approved`, `uplinked`, `verified`, `needs_iteration`, `rejected` or
              `superseded`.
          tool:
            description: Tool.
            type: string
          updated_at:
            description: RFC 3339.
            type: string
          verifications:
            description: Verifications, oldest first.
            items:
              $ref: '#/components/schemas/VerificationSummary'
            type: array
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
        type: object
      description: A placement.
    PlacementStatus:
      description: 'A placement''s status in the review workflow: one of `proposed`, `approved`, `uplinked`, `verified`, `needs_iteration`, `rejected`, `superseded`.'
      enum:
      - proposed
      - approved
      - uplinked
      - verified
      - needs_iteration
      - rejected
      - superseded
      type: string
    Plan:
      description: The immutable part of a placement (stored as it was computed).
      properties:
        branch:
          description: Configuration branch.
          type: string
        corrected_target:
          $ref: '#/components/schemas/TargetPose'
          description: The target to command.
        correction:
          $ref: '#/components/schemas/Correction'
          description: The correction.
        joint_change_rad:
          description: Corrected minus uncorrected, radians.
          items:
            format: double
            type: number
          type: array
        joints_rad:
          description: Joints for the corrected target, radians.
          items:
            format: double
            type: number
          type: array
        locality_floor_m:
          description: |-
            The locality model's floor, metres: the error its verifications show at distance
            0, the noise of the two looks a verification compares (null: no model; absent in
            older plans).
          format: double
          type:
          - number
          - 'null'
        locality_samples:
          description: 'The verifications the locality model behind both was fitted to (null: none yet).'
          minimum: 0
          type:
          - integer
          - 'null'
        pointing:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/Pointing'
            description: |-
              Whether the plan corrected the pointing, and from which source (absent in plans
              made before full-pose corrections existed).
        pointing_residual_rad:
          description: IK pointing residual, radians.
          format: double
          type: number
        position_residual_m:
          description: IK position residual, metres.
          format: double
          type: number
        predicted_error_m:
          description: Predicted error of the reuse, metres (null without a locality model).
          format: double
          type:
          - number
          - 'null'
        predicted_error_upper_m:
          description: Its 95 % upper prediction bound, metres (null below 19 verifications).
          format: double
          type:
          - number
          - 'null'
        reuse_distance_m:
          description: |-
            The distance both are judged at, metres: the source's distance, or for a blend the
            weighted mean of its sources' distances, at which its verification also enters the
            locality history (null: no correction; absent in older plans).
          format: double
          type:
          - number
          - 'null'
        target:
          $ref: '#/components/schemas/TargetPose'
          description: The designated target.
        target_pixels:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/TriangulatedTarget'
            description: Present when the target was given as pixels.
        tolerance_m:
          description: Accuracy required, metres.
          format: double
          type: number
        uncorrected_joints_rad:
          description: Joints for the uncorrected target, radians.
          items:
            format: double
            type: number
          type: array
        warnings:
          description: Warnings.
          items:
            $ref: '#/components/schemas/Warning'
          type: array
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
      type: object
    Pointing:
      additionalProperties: false
      description: Whether and how a plan corrected the pointing.
      properties:
        angle_rad:
          description: Its angle, radians.
          format: double
          type:
          - number
          - 'null'
        applied:
          description: Whether it applied one.
          type: boolean
        cached_correction_id:
          description: The cached correction it came from (null when none, or from a vector).
          format: int64
          type:
          - integer
          - 'null'
        correction_id:
          description: The full-pose vector it came from (null when none, or from a cached correction).
          format: int64
          type:
          - integer
          - 'null'
        distance_m:
          description: Distance from the target to the source's anchor, metres.
          format: double
          type:
          - number
          - 'null'
        pointing_change_rad:
          description: Commanded minus designated azimuth and elevation, radians.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        requested:
          description: Whether the plan asked for a pointing correction.
          type: boolean
        rotation:
          description: The rotation applied to the designated pointing, rover frame, row-major.
          items:
            items:
              format: double
              type: number
            type: array
          type:
          - array
          - 'null'
        sol:
          description: Sol of the source (the cached correction's last).
          format: int64
          maximum: 1000000
          minimum: 0
          type:
          - integer
          - 'null'
      required:
      - requested
      - applied
      - pointing_change_rad
      type: object
    Policy:
      description: 'How a plan picks its correction (default `nearest`; `cached` needs `cached_correction_id`): one of `nearest`, `idw`, `none`, `cached`.'
      enum:
      - nearest
      - idw
      - none
      - cached
      type: string
    PoseCorrection:
      additionalProperties: false
      description: |-
        A full-pose correction: the rigid map from a pose as the cameras see it to the pose to
        command, about the fiducial's seen origin `t_vis`:
        `x ↦ t_vis + translation_m + rotation·(x − t_vis)`.
      properties:
        angle_rad:
          description: The rotation's angle, radians.
          format: double
          type: number
        pointing_correction_rad:
          description: |-
            Azimuth and elevation of the fiducial's z-axis, kinematic minus seen, radians (the
            azimuth is ill-conditioned when the axis is near vertical; the rotation is what is
            applied).
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        rotation:
          description: '`R_kin·R_visᵀ` in the rover frame, row-major.'
          items:
            items:
              format: double
              type: number
            type: array
          type: array
        translation_m:
          description: '`t_kin − t_vis` (the vector of the fiducial''s origin), metres.'
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
      required:
      - rotation
      - translation_m
      - pointing_correction_rad
      - angle_rad
      type: object
    Problem:
      description: An RFC 9457 problem (extra members carry what was measured).
      properties:
        detail:
          description: This occurrence.
          type: string
        status:
          description: HTTP status.
          format: int32
          minimum: 0
          type: integer
        title:
          description: Short summary.
          type: string
        type:
          description: URI naming the problem kind, `urn:epec:problem:<slug>`.
          type: string
      required:
      - type
      - title
      - status
      - detail
      type: object
    ProjectRequest:
      additionalProperties: false
      description: '`POST /v1/geometry/project`.'
      properties:
        camera:
          $ref: '#/components/schemas/CameraInput'
          description: The camera.
        point_m:
          description: Rover-frame point, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
      required:
      - camera
      - point_m
      type: object
    ProjectResponse:
      description: Projection result.
      properties:
        in_image:
          description: Whether the pixel is on the image.
          type: boolean
        jacobian_px_per_m:
          description: 2×3, row-major
          items:
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          maxItems: 2
          minItems: 2
          type: array
        pixel:
          description: '`(sample, line)`.'
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        range_m:
          description: Distance along A, metres.
          format: double
          type: number
        warnings:
          description: Warnings about the camera models as given (an axis that is not unit length).
          items:
            $ref: '#/components/schemas/Warning'
          type: array
      required:
      - pixel
      - range_m
      - jacobian_px_per_m
      - in_image
      - warnings
      type: object
    ProposalKind:
      description: 'What a model proposal would add: one of `arm_model`, `stereo_pair`.'
      enum:
      - arm_model
      - stereo_pair
      type: string
    ProposalStatus:
      description: 'A model proposal''s status (`approved` once a second person approved it): one of `proposed`, `approved`.'
      enum:
      - proposed
      - approved
      type: string
    ProposedCameras:
      description: Adjusted cameras, as JPL model files.
      properties:
        left:
          description: Left eye.
          type: string
        right:
          description: Right eye.
          type: string
      required:
      - left
      - right
      type: object
    Ready:
      description: '`GET /readyz`.'
      properties:
        frozen_plans_checked:
          description: |-
            Approved and uplinked plans (those that can still fly) whose frozen uplink product
            was rebuilt and matched.
          minimum: 0
          type: integer
        rovers:
          description: Rovers in the database (read with a real query).
          format: int64
          type: integer
        status:
          description: '`ready`.'
          type: string
      required:
      - status
      - rovers
      - frozen_plans_checked
      type: object
    ReportSettings:
      description: The settings a report was made with.
      properties:
        cell_m:
          description: Cell edge, metres.
          format: double
          type: number
        change_alpha:
          description: Family-wise false-alarm probability of the change test.
          format: double
          type: number
        recent_sols:
          description: Recent window, sols.
          format: int64
          type: integer
        shift_threshold_mm:
          description: Shift threshold, mm.
          format: double
          type: number
        threshold_mm:
          description: Level threshold, mm.
          format: double
          type: number
        trend_threshold_mm_per_100_sols:
          description: Trend threshold, mm per 100 sols.
          format: double
          type: number
      required:
      - cell_m
      - threshold_mm
      - trend_threshold_mm_per_100_sols
      - shift_threshold_mm
      - recent_sols
      - change_alpha
      type: object
    Role:
      description: 'A token''s role: one of `viewer`, `planner`, `reviewer`, `operator`, `admin`.'
      enum:
      - viewer
      - planner
      - reviewer
      - operator
      - admin
      type: string
    RoverDetail:
      description: '`GET /v1/rovers/{rover}`.'
      properties:
        arm_model:
          $ref: '#/components/schemas/ArmModelVersion'
          description: Current arm model.
        created_at:
          description: RFC 3339.
          type: string
        display_name:
          description: Human name.
          type: string
        name:
          description: Short name.
          type: string
        notes:
          description: Provenance notes.
          type: string
        stereo_pairs:
          description: Current stereo pairs.
          items:
            $ref: '#/components/schemas/StereoPairVersion'
          type: array
      required:
      - name
      - display_name
      - notes
      - arm_model
      - stereo_pairs
      - created_at
      type: object
    RoverList:
      description: '`GET /v1/rovers`.'
      properties:
        items:
          description: The rovers.
          items:
            $ref: '#/components/schemas/RoverSummary'
          type: array
      required:
      - items
      type: object
    RoverSummary:
      description: A rover in a listing.
      properties:
        arm_model_version:
          description: Current arm-model version.
          format: int64
          type: integer
        created_at:
          description: RFC 3339.
          type: string
        display_name:
          description: Human name.
          type: string
        name:
          description: Short name.
          type: string
        notes:
          description: Provenance notes.
          type: string
        stereo_pairs:
          description: Current stereo-pair versions.
          items:
            $ref: '#/components/schemas/VersionRef'
          type: array
      required:
      - name
      - display_name
      - notes
      - arm_model_version
      - stereo_pairs
      - created_at
      type: object
    SeriesPoint:
      description: One vector in a series.
      properties:
        components_mm:
          description: Components, millimetres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        correction_id:
          description: Correction id.
          format: int64
          type: integer
        magnitude_mm:
          description: Magnitude, millimetres.
          format: double
          type: number
        sol:
          description: Sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      required:
      - correction_id
      - sol
      - magnitude_mm
      - components_mm
      type: object
    Share:
      description: One group's share of the fitted correction field.
      properties:
        confounded_with:
          description: Groups it shares an unidentifiable combination with.
          items:
            type: string
          type: array
        description:
          description: The group in words.
          type: string
        group:
          description: |-
            `joint1_offset` … `joint5_offset`, `link_lengths`, `base`, `camera_pose`,
            `ranging_intrinsics`.
          type: string
        share:
          description: Share of the fitted field (shares add to 1; negative opposes the rest).
          format: double
          type: number
        share_sd:
          description: Its standard deviation over posterior draws within what the data determine.
          format: double
          type: number
      required:
      - group
      - description
      - share
      - share_sd
      - confounded_with
      type: object
    SolMedian:
      description: The medians of one sol.
      properties:
        components_mm:
          description: Median of each component (x, y, z in the rover frame), millimetres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        magnitude_mm:
          description: Median correction magnitude, millimetres.
          format: double
          type: number
        sol:
          description: Sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        vectors:
          description: Vectors that sol.
          minimum: 0
          type: integer
      required:
      - sol
      - vectors
      - magnitude_mm
      - components_mm
      type: object
    Source:
      description: One vector that contributed to a correction.
      properties:
        correction_id:
          description: Correction id.
          format: int64
          type: integer
        distance_m:
          description: Distance from the target, metres.
          format: double
          type: number
        gravity_angle_rad:
          description: |-
            Angle between its gravity direction and the plan's `gravity_rover`, radians (null
            when either is unknown).
          format: double
          type:
          - number
          - 'null'
        sol:
          description: Its sol.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        weight:
          description: Weight in the blend.
          format: double
          type: number
      required:
      - correction_id
      - distance_m
      - sol
      - weight
      type: object
    StereoPairInput:
      additionalProperties: false
      description: A stereo pair to register (a new version when the name exists).
      properties:
        expected_current_version:
          description: Refuse with 409 unless the pair's current version is this (0 for a new name).
          format: int64
          type:
          - integer
          - 'null'
        left:
          $ref: '#/components/schemas/CameraInput'
          description: Left eye.
        name:
          description: Pair name, e.g. `front_hazcam`.
          type: string
        notes:
          description: Provenance notes (say here when an eye is a stand-in).
          type: string
        pixel_sigma_px:
          description: |-
            σ of the fiducial detection in these images, pixels (0 to 10; default 0.3): the
            stereo part of every correction vector's covariance.
          exclusiveMinimum: 0
          format: double
          maximum: 10.0
          type:
          - number
          - 'null'
        right:
          $ref: '#/components/schemas/CameraInput'
          description: Right eye.
      required:
      - name
      - left
      - right
      type: object
    StereoPairVersion:
      description: A stereo-pair version.
      properties:
        created_at:
          description: RFC 3339.
          type: string
        left_model:
          description: Left eye, JPL text.
          type: string
        name:
          description: Pair name.
          type: string
        notes:
          description: Provenance notes.
          type: string
        pixel_sigma_px:
          description: σ of its fiducial detection, pixels.
          format: double
          type: number
        right_model:
          description: Right eye, JPL text.
          type: string
        version:
          description: Version number.
          format: int64
          type: integer
      required:
      - name
      - version
      - left_model
      - right_model
      - notes
      - created_at
      - pixel_sigma_px
      type: object
    TagReading:
      description: What an AprilTag's 36 data cells read as.
      properties:
        hamming_bits:
          description: Cells that read differently from that id's code (at most 2 are accepted).
          format: int32
          minimum: 0
          type: integer
        id:
          description: |-
            The family's id nearest the cells read (the arm model's, or the tag is not
            found).
          minimum: 0
          type: integer
      required:
      - id
      - hamming_bits
      type: object
    TargetInput:
      description: 'A placement target: a pose, or stereo pixels plus pointing.'
      oneOf:
      - $ref: '#/components/schemas/TargetPose'
        description: Position and pointing.
      - $ref: '#/components/schemas/PixelTarget'
        description: Stereo pixels and pointing.
    TargetPose:
      additionalProperties: false
      description: |-
        A tool pose target: position plus pointing of the tool's z-axis (MER's azimuth and
        elevation; rover frame, z down, so positive elevation points down).
      properties:
        azimuth_rad:
          description: Azimuth of the tool z-axis, radians.
          format: double
          type: number
        elevation_rad:
          description: Elevation of the tool z-axis, radians.
          format: double
          type: number
        position_m:
          description: Tool point in the rover frame, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
      required:
      - position_m
      - azimuth_rad
      - elevation_rad
      type: object
    TokenInfo:
      description: A token as listed (never its secret).
      properties:
        created_at:
          description: RFC 3339.
          type: string
        name:
          description: Name.
          type: string
        revoked_at:
          description: RFC 3339, when revoked.
          type:
          - string
          - 'null'
        roles:
          description: Roles.
          items:
            $ref: '#/components/schemas/Role'
          type: array
      required:
      - name
      - roles
      - created_at
      type: object
    TokenList:
      description: '`GET /v1/tokens`.'
      properties:
        items:
          description: Every token, by name.
          items:
            $ref: '#/components/schemas/TokenInfo'
          type: array
      required:
      - items
      type: object
    TokenRequest:
      additionalProperties: false
      description: '`POST /v1/tokens`.'
      properties:
        name:
          description: |-
            Unique name, the actor of everything done with the token: 1–64 letters, digits,
            `.`, `_`, `@`, `-`.
          maxLength: 64
          minLength: 1
          pattern: ^[A-Za-z0-9._@-]{1,64}$
          type: string
        roles:
          description: 'Its roles, each once: viewer, planner, reviewer, operator, admin.'
          items:
            $ref: '#/components/schemas/Role'
          maxItems: 5
          minItems: 1
          type: array
          uniqueItems: true
      required:
      - name
      - roles
      type: object
    TransitionRequest:
      additionalProperties: false
      description: '`POST /v1/placements/{id}/approve | reject | uplink`.'
      properties:
        actor:
          description: Who (or the `X-Epec-Actor` header); required.
          type:
          - string
          - 'null'
        comment:
          description: Why.
          type: string
        sol:
          description: Sol of the decision.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      required:
      - sol
      - comment
      type: object
    Trend:
      description: A robust trend of per-sol medians.
      properties:
        ci_mm_per_100_sols:
          description: |-
            Sen's 95 % confidence interval of the slope `[low, high]`, mm per 100 sols, from
            the exact distribution of Kendall's S up to 100 sols (null with fewer than 5 sols:
            no interval between two pairwise slopes covers 95 % then).
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        discovery:
          description: |-
            Whether the trend is one of the report's discoveries: its p-value passes the
            Benjamini–Hochberg step-up over every trend of the report at the report's
            `multiple_testing.trend_fdr`. Trend alerts need it.
          type: boolean
        intercept_mm:
          description: The line's value at the first sol, mm (median of `y − slope·sol`, then moved there).
          format: double
          type:
          - number
          - 'null'
        p_value:
          description: |-
            Two-sided p-value of Kendall's test of no trend (exact up to 100 sols; null with
            fewer than 3 sols).
          format: double
          type:
          - number
          - 'null'
        significant:
          description: Whether the interval excludes zero (this trend alone, at 95 %).
          type: boolean
        slope_mm_per_100_sols:
          description: Theil–Sen slope, mm per 100 sols (null with fewer than 3 sols).
          format: double
          type:
          - number
          - 'null'
        sols:
          description: Sols behind it (the number of medians).
          minimum: 0
          type: integer
        vectors:
          description: Vectors behind it.
          minimum: 0
          type: integer
      required:
      - significant
      - discovery
      - vectors
      - sols
      type: object
    TriangulateRequest:
      additionalProperties: false
      description: '`POST /v1/geometry/triangulate`.'
      properties:
        left:
          $ref: '#/components/schemas/CameraInput'
          description: Left camera.
        left_pixel:
          description: Left pixel.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        min_convergence_rad:
          description: Minimum convergence angle, radians (default 0.005).
          format: double
          type:
          - number
          - 'null'
        right:
          $ref: '#/components/schemas/CameraInput'
          description: Right camera.
        right_pixel:
          description: Right pixel.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        sigma_px:
          description: Pixel σ for the covariance (default 0.5), in (0, 100].
          exclusiveMinimum: 0
          format: double
          maximum: 100
          type:
          - number
          - 'null'
      required:
      - left
      - right
      - left_pixel
      - right_pixel
      type: object
    TriangulateResponse:
      description: A triangulated point.
      properties:
        convergence_angle_rad:
          description: Angle between the rays, radians.
          format: double
          type: number
        covariance_m2:
          description: 3×3, row-major
          items:
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          maxItems: 3
          minItems: 3
          type: array
        point_m:
          description: Midpoint of closest approach, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        range_m:
          description: Distance along each ray, metres.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
        ray_gap_m:
          description: Ray gap, metres.
          format: double
          type: number
        warnings:
          description: Warnings about the camera models as given (an axis that is not unit length).
          items:
            $ref: '#/components/schemas/Warning'
          type: array
      required:
      - point_m
      - ray_gap_m
      - convergence_angle_rad
      - range_m
      - covariance_m2
      - warnings
      type: object
    TriangulatedTarget:
      description: A target given as pixels, with its triangulation.
      properties:
        pixels:
          $ref: '#/components/schemas/PixelTarget'
          description: What was sent.
        ray_gap_m:
          description: Ray gap, metres.
          format: double
          type: number
        stereo_pair_version:
          description: Stereo-pair version used.
          format: int64
          type: integer
      required:
      - pixels
      - stereo_pair_version
      - ray_gap_m
      type: object
    UnprojectRequest:
      additionalProperties: false
      description: '`POST /v1/geometry/unproject`.'
      properties:
        camera:
          $ref: '#/components/schemas/CameraInput'
          description: The camera.
        pixel:
          description: '`(sample, line)`.'
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type: array
      required:
      - camera
      - pixel
      type: object
    UnprojectResponse:
      description: A ray.
      properties:
        direction:
          description: Unit direction.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        in_image:
          description: Whether the pixel is on the image.
          type: boolean
        origin_m:
          description: Origin, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        warnings:
          description: Warnings about the camera models as given (an axis that is not unit length).
          items:
            $ref: '#/components/schemas/Warning'
          type: array
      required:
      - origin_m
      - direction
      - in_image
      - warnings
      type: object
    VerificationRequest:
      additionalProperties: false
      description: '`POST /v1/placements/{id}/verification`: the fiducial seen after the move.'
      properties:
        actor:
          description: Who (or the `X-Epec-Actor` header); required.
          type:
          - string
          - 'null'
        comment:
          description: Comment.
          type:
          - string
          - 'null'
        corners:
          description: |-
            For a fiducial with a corner layout in the arm model: each corner's pixels, in the
            layout's order (in place of `left_pixel` and `right_pixel`). The service
            triangulates each corner and fits the fiducial's pose.
          items:
            $ref: '#/components/schemas/CornerPixelsInput'
          maxItems: 64
          minItems: 1
          type:
          - array
          - 'null'
        detector:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/Detector'
            description: |-
              What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
              any saturated pixel in the fiducial rejects the vector (`saturated`).
        fiducial:
          description: Fiducial tool-frame name.
          type: string
        gravity_rover:
          description: |-
            The gravity direction in the rover frame when the images were taken (a unit
            vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
            tilt, so placements can prefer vectors measured at a similar attitude.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        joints_rad:
          description: Joint angles reported after the move, radians.
          items:
            format: double
            type: number
          type: array
        left_pixel:
          description: |-
            Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
            fiducial (or a fiducial's origin). Give these or `corners`.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        right_pixel:
          description: Fiducial pixel, right image.
          items:
            format: double
            type: number
          maxItems: 2
          minItems: 2
          type:
          - array
          - 'null'
        sol:
          description: Sol of the images.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        stereo_pair:
          description: Stereo pair name.
          type: string
        temperatures_c:
          additionalProperties:
            format: double
            type: number
          description: |-
            Joint temperatures when the images were taken, °C by name (at most 32; −273.15
            to 200 °C).
          maxProperties: 32
          propertyNames:
            type: string
          type:
          - object
          - 'null'
        tolerance_m:
          description: |-
            Optional, metres. The verification is always judged against the tolerance the plan
            was approved with; a value other than that one is refused (422
            `tolerance-mismatch`) and nothing is stored.
          format: double
          type:
          - number
          - 'null'
      required:
      - sol
      - fiducial
      - joints_rad
      - stereo_pair
      type: object
    VerificationResponse:
      description: The outcome of a verification.
      properties:
        final_error_m:
          description: '`|vision-estimated tool position − target|`, metres.'
          format: double
          type: number
        id:
          description: Verification id.
          format: int64
          type: integer
        joint_tracking_rad:
          description: |-
            Reported minus uplinked joints, radians, each the short way round. A verification
            whose joints differ from the plan's by more than the service's tracking tolerance
            (default 0.01 rad) is refused with `joints-off-plan` and stores nothing.
          items:
            format: double
            type: number
          type: array
        next_placement:
          oneOf:
          - type: 'null'
          - $ref: '#/components/schemas/PlacementResponse'
            description: The next iteration, proposed, for a miss.
        observation:
          $ref: '#/components/schemas/ObservationResponse'
          description: The verification's observation (its vector is stored).
        placement_id:
          description: Placement verified.
          format: int64
          type: integer
        status:
          allOf:
          - $ref: '#/components/schemas/VerificationStatus'
          description: '`verified` or `needs_iteration`.'
        tolerance_m:
          description: Tolerance used, metres.
          format: double
          type: number
        vision_tool_position_m:
          description: Where the cameras see the tool, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        warnings:
          description: Warnings.
          items:
            $ref: '#/components/schemas/Warning'
          type: array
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
      type: object
    VerificationStatus:
      description: 'What a verification found: one of `verified`, `needs_iteration`.'
      enum:
      - verified
      - needs_iteration
      type: string
    VerificationSummary:
      description: A verification summary in a placement.
      properties:
        final_error_m:
          description: Final error, metres.
          format: double
          type: number
        id:
          description: Verification id.
          format: int64
          type: integer
        next_placement_id:
          description: The next iteration's placement.
          format: int64
          type:
          - integer
          - 'null'
        observation_id:
          description: Its observation.
          format: int64
          type: integer
        sol:
          description: Sol of the images.
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
        status:
          allOf:
          - $ref: '#/components/schemas/VerificationStatus'
          description: '`verified` or `needs_iteration`.'
        tolerance_m:
          description: Tolerance, metres.
          format: double
          type: number
      required:
      - id
      - sol
      - final_error_m
      - tolerance_m
      - status
      - observation_id
      type: object
    VersionRef:
      description: A model version reference.
      properties:
        name:
          description: Name (stereo pairs) or `arm`.
          type: string
        version:
          description: Version number.
          format: int64
          type: integer
      required:
      - name
      - version
      type: object
    Versions:
      description: The model versions of the vectors a report read.
      properties:
        arm_model_versions:
          description: Arm-model versions.
          items:
            format: int64
            type: integer
          type: array
        stereo_pairs:
          description: Stereo pairs and versions.
          items:
            $ref: '#/components/schemas/VersionRef'
          type: array
      required:
      - arm_model_versions
      - stereo_pairs
      type: object
    Warning:
      description: A warning for reviewers.
      properties:
        code:
          description: Stable code.
          type: string
        message:
          description: A sentence with the numbers.
          type: string
      required:
      - code
      - message
      type: object
    Waypoint:
      additionalProperties: false
      description: One waypoint.
      properties:
        position_m:
          description: Where the tool should get to, metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        rotation:
          description: |-
            The orientation to hold, a rotation matrix by rows (default identity: the
            measurements' rotations are then the orientation error itself).
          items:
            items:
              format: double
              type: number
            maxItems: 3
            minItems: 3
            type: array
          maxItems: 3
          minItems: 3
          type:
          - array
          - 'null'
        rotation_tolerance_rad:
          description: |-
            Largest angle between the measured and the wanted orientation, radians (0 to π;
            none: no rotation bound).
          format: double
          maximum: 3.141592653589793
          minimum: 0
          type:
          - number
          - 'null'
      required:
      - position_m
      type: object
    WaypointCheckRequest:
      additionalProperties: false
      description: A waypoint check.
      properties:
        consecutive:
          description: Consecutive crossings that complete a waypoint (N, at least 1).
          maximum: 10000
          minimum: 1
          type: integer
        measurements:
          description: The measured poses, in time order.
          items:
            $ref: '#/components/schemas/Measurement'
          type: array
        start_m:
          description: Where the motion starts (the first waypoint's approach runs from here), metres.
          items:
            format: double
            type: number
          maxItems: 3
          minItems: 3
          type: array
        waypoints:
          description: The waypoints, in order.
          items:
            $ref: '#/components/schemas/Waypoint'
          maxItems: 1000
          type: array
      required:
      - waypoints
      - start_m
      - consecutive
      - measurements
      type: object
    WaypointCheckResponse:
      description: The answer of a waypoint check.
      properties:
        waypoints:
          description: One per waypoint, in order.
          items:
            $ref: '#/components/schemas/WaypointResult'
          type: array
      required:
      - waypoints
      type: object
    WaypointResult:
      description: What became of one waypoint.
      properties:
        achieved:
          description: Whether it was achieved.
          type: boolean
        measurement_index:
          description: 'Index of the measurement that completed its run of N crossings (null: not achieved).'
          minimum: 0
          type:
          - integer
          - 'null'
      required:
      - achieved
      type: object
  securitySchemes:
    bearer:
      description: A token from `epec token create` or `POST /v1/tokens`.
      scheme: bearer
      type: http
info:
  description: 'EPEC ground-operations planning for planetary rover arms: correction vectors from fiducial observations, corrected placements with a review workflow, and the geometry tools behind them. Units are in every field name; errors are RFC 9457 problem+json.'
  license:
    identifier: Apache-2.0
    name: Apache-2.0
  title: epec
  version: 0.1.0
openapi: 3.1.0
paths:
  /healthz:
    get:
      operationId: health
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
          description: ''
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
      security: []
      summary: Liveness and database check.
      tags:
      - service
  /metrics:
    get:
      operationId: metrics_handler
      responses:
        '200':
          content:
            text/plain:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Prometheus text exposition of the process's metrics: requests and latency histograms
        by route, method and status; database write latency; group-commit sizes; stored vectors.
      tags:
      - service
  /readyz:
    get:
      operationId: ready
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
          description: ''
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
      security: []
      summary: |-
        Readiness: the database answers a real query (the rovers it holds), and the frozen
        uplink product of every plan that can still fly (approved or uplinked) still matches its
        plan (rechecked at most once a minute).
      tags:
      - service
  /v1/audit:
    get:
      operationId: audit
      parameters:
      - description: Token name.
        in: query
        name: principal
        required: false
        schema:
          type: string
      - description: Action, e.g. `placement.approve`.
        in: query
        name: action
        required: false
        schema:
          type: string
      - description: Resource, e.g. `/v1/placements/12`.
        in: query
        name: resource
        required: false
        schema:
          type: string
      - description: Earliest time, RFC 3339 UTC, inclusive.
        in: query
        name: since
        required: false
        schema:
          type: string
      - description: Latest time, RFC 3339 UTC, exclusive.
        in: query
        name: until
        required: false
        schema:
          type: string
      - description: Page size, 1–1000 (default 100).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          maximum: 1000
          minimum: 1
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/AuditPage'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        The audit trail: every mutation and every refused attempt, oldest first, filtered and
        paged.
      tags:
      - tokens and audit
  /v1/geometry/fk:
    post:
      operationId: fk
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              joints_rad:
              - 0.05
              - 0.45
              - 1.05
              - 0.05
              - 0.0
              rover: mer-b
              tool: turret
            schema:
              $ref: '#/components/schemas/FkRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FkResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Forward kinematics of a tool.
      tags:
      - geometry
  /v1/geometry/ik:
    post:
      operationId: ik
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              rover: mer-b
              target:
                azimuth_rad: 0.0
                elevation_rad: 1.5707963267948966
                position_m:
                - 1.023
                - -0.017
                - 0.345
              tool: apxs
            schema:
              $ref: '#/components/schemas/IkRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                oneOf:
                - $ref: '#/components/schemas/IkSolution'
                - $ref: '#/components/schemas/IkAllResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Inverse kinematics for `(x, y, z, azimuth, elevation)`; with a seed, the nearest
        solution in the seed's branch; with `all`, every solution.
      tags:
      - geometry
  /v1/geometry/project:
    post:
      operationId: project
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              camera:
                a:
                - 1.0
                - 0.0
                - 0.0
                c:
                - 0.0
                - 0.0
                - 0.0
                h:
                - 512.0
                - 500.0
                - 0.0
                kind: cahv
                v:
                - 512.0
                - 0.0
                - 500.0
              point_m:
              - 2.0
              - 0.1
              - 0.2
            schema:
              $ref: '#/components/schemas/ProjectRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProjectResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Project a rover-frame point through a camera.
      tags:
      - geometry
  /v1/geometry/triangulate:
    post:
      operationId: triangulate
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TriangulateRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TriangulateResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Triangulate a pixel pair, with the position covariance for a pixel σ.
      tags:
      - geometry
  /v1/geometry/unproject:
    post:
      operationId: unproject
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/UnprojectRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/UnprojectResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Unproject a pixel to a ray.
      tags:
      - geometry
  /v1/observations/{id}:
    get:
      operationId: get_observation
      parameters:
      - description: Observation id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationResponse'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One observation.
      tags:
      - observations
  /v1/observations/{id}/crops/{eye}:
    get:
      operationId: get_crop
      parameters:
      - description: Observation id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: '`left.png` or `right.png`'
        in: path
        name: eye
        required: true
        schema:
          type: string
      responses:
        '200':
          content:
            image/png:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        One eye's crop of an observation made from images (at most 128 × 128 pixels), with
        the found pixel marked by a green cross and the predicted one by a red ring.
      tags:
      - observations
  /v1/placements/{id}:
    get:
      operationId: get_placement
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One placement with its history and verifications.
      tags:
      - placements
  /v1/placements/{id}/approve:
    post:
      operationId: approve
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              comment: reviewed
              sol: 699
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
          description: ''
          links:
            GetPlacement:
              operationId: get_placement
              parameters:
                id: $response.body#/id
            Uplink:
              operationId: uplink
              parameters:
                id: $response.body#/id
              requestBody:
                comment: in the sequence
                sol: 699
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Approve a proposed placement after review.
      tags:
      - placements
  /v1/placements/{id}/locality.svg:
    get:
      operationId: locality_svg
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: |-
          `current` (the default): the verifications of the current arm-model and
          stereo-pair versions, which the plans' predictions rest on; `all`: every version's,
          with the model refitted to them.
        in: query
        name: versions
        required: false
        schema:
          $ref: '#/components/schemas/LocalityVersions'
      responses:
        '200':
          content:
            image/svg+xml:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        A plan's predicted error against distance to its source vector, with the rover's
        verified placements (distance to the vector they reused, final error) behind it.
      tags:
      - reports
  /v1/placements/{id}/reject:
    post:
      operationId: reject
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              comment: withdrawn
              sol: 699
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Reject a proposed or approved placement.
      tags:
      - placements
  /v1/placements/{id}/review:
    get:
      operationId: review
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            text/html:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        The review page of a placement: targets, the correction and its sources, joints and
        their changes, the predicted error with its basis, every warning, the locality and
        field plots, the history and the verifications. Self-contained HTML.
      tags:
      - reports
  /v1/placements/{id}/uplink:
    post:
      operationId: uplink
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              comment: in the sequence
              sol: 699
            schema:
              $ref: '#/components/schemas/TransitionRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
          description: ''
          links:
            GetPlacement:
              operationId: get_placement
              parameters:
                id: $response.body#/id
            Verify:
              operationId: verify
              parameters:
                id: $response.body#/id
              requestBody:
                fiducial: turret
                joints_rad:
                - 0.085216077
                - 1.127359316
                - -1.026139342
                - -1.672016328
                - -0.000011017
                left_pixel:
                - 516.286
                - 526.998
                right_pixel:
                - 442.047
                - 526.966
                sol: 701
                stereo_pair: front_hazcam
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Mark an approved placement as uplinked.
      tags:
      - placements
  /v1/placements/{id}/uplink-product:
    get:
      operationId: uplink_product
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                type: object
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        The uplink product frozen at approval: canonical JSON (RFC 8785), the same bytes every
        time, with `ETag: "sha256:<hex>"`. These are the bytes the sequencing tools receive.
      tags:
      - placements
  /v1/placements/{id}/verification:
    post:
      operationId: verify
      parameters:
      - description: Placement id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              fiducial: turret
              joints_rad:
              - 0.085216077
              - 1.127359316
              - -1.026139342
              - -1.672016328
              - -0.000011017
              left_pixel:
              - 516.286
              - 526.998
              right_pixel:
              - 442.047
              - 526.966
              sol: 701
              stereo_pair: front_hazcam
            schema:
              $ref: '#/components/schemas/VerificationRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/VerificationResponse'
          description: ''
          links:
            GetPlacement:
              operationId: get_placement
              parameters:
                id: $response.body#/placement_id
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Verify an uplinked placement from the fiducial seen after the move. Within the
        tolerance it is `verified`; otherwise `needs_iteration` with the next iteration proposed.
      tags:
      - placements
  /v1/rovers:
    get:
      operationId: list_rovers
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverList'
          description: ''
          links:
            CreateObservation:
              operationId: create_observation
              parameters:
                rover: $response.body#/items/1/name
              requestBody:
                fiducial: turret
                joints_rad:
                - 0.05
                - 0.45
                - 1.05
                - 0.05
                - 0.0
                left_pixel:
                - 503.759
                - 572.667
                right_pixel:
                - 440.874
                - 572.425
                sol: 698
                stereo_pair: front_hazcam
            CreatePlacement:
              operationId: create_placement
              parameters:
                rover: $response.body#/items/1/name
              requestBody:
                comment: ''
                max_distance_m: 0.1
                policy: nearest
                sol: 699
                target:
                  azimuth_rad: 0.0
                  elevation_rad: 1.5707963267948966
                  position_m:
                  - 1.023
                  - -0.017
                  - 0.345
                tool: apxs
            GetRover:
              operationId: get_rover
              parameters:
                rover: $response.body#/items/1/name
            ListCorrections:
              operationId: list_corrections
              parameters:
                rover: $response.body#/items/1/name
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: List the rovers with their current model versions.
      tags:
      - rovers
    post:
      operationId: create_rover
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CreateRoverRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverDetail'
          description: ''
          links:
            GetRover:
              operationId: get_rover
              parameters:
                rover: $response.body#/name
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Register a rover with its arm model (version 1) and stereo pairs.
      tags:
      - rovers
  /v1/rovers/{rover}:
    get:
      operationId: get_rover
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RoverDetail'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One rover with its current arm model and stereo pairs.
      tags:
      - rovers
  /v1/rovers/{rover}/arm-models:
    post:
      operationId: add_arm_model
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ArmModelRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ArmModelVersion'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Register a new arm-model version (history is kept; observations and plans record the
        version they used).
      tags:
      - rovers
  /v1/rovers/{rover}/cached-corrections:
    get:
      operationId: list_cached
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: At most this many (1 to 100; default 100).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          maximum: 100
          minimum: 1
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CachedCorrectionList'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: A rover's cached corrections, by id.
      tags:
      - cached corrections
    post:
      operationId: create_cached
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              comment: the sol-698 pose, imaged repeatedly
              fiducial: turret
              joints_rad:
              - 0.05
              - 0.45
              - 1.05
              - 0.05
              - 0.0
              stereo_pair: front_hazcam
            schema:
              $ref: '#/components/schemas/CacheRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CachedCorrectionResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Cache a correction: average the accepted observations of one arm pose (the fiducial,
        its joints within `joint_tolerance_rad`, the current arm model and the pair's current
        version) into one estimate; on SE(3) when every member is a full-pose sighting. The
        observations stay in history; caching again makes a new cached correction.
      tags:
      - cached corrections
  /v1/rovers/{rover}/cached-corrections/{id}:
    get:
      operationId: get_cached
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: Cached correction id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CachedCorrectionResponse'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One cached correction.
      tags:
      - cached corrections
  /v1/rovers/{rover}/corrections:
    get:
      operationId: list_corrections
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: '`X,Y,Z` in metres: only vectors anchored within `radius_m` of it.'
        in: query
        name: near
        required: false
        schema:
          type: string
      - description: Radius for `near`, metres (required with it).
        in: query
        name: radius_m
        required: false
        schema:
          format: double
          type: number
      - description: First sol, inclusive.
        in: query
        name: sol_min
        required: false
        schema:
          format: int64
          type: integer
      - description: Last sol, inclusive.
        in: query
        name: sol_max
        required: false
        schema:
          format: int64
          type: integer
      - description: Page size, 1–1000 (default 100).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      - description: Only vectors that may be applied.
        in: query
        name: accepted_only
        required: false
        schema:
          type: boolean
      - description: |-
          `json` (default: one page), or an export of the whole filtered history from
          `cursor` on: `csv` (as `Accept: text/csv` asks) or `jsonl` (one JSON object a
          line). An export takes no `limit`.
        in: query
        name: format
        required: false
        schema:
          allOf:
          - $ref: '#/components/schemas/HistoryFormat'
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CorrectionPage'
            application/x-ndjson:
              schema:
                type: string
            text/csv:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Correction history: by location (`near` + `radius_m`), sol range, paged by id; or the
        whole filtered history as CSV (`format=csv` or `Accept: text/csv`) or JSON lines
        (`format=jsonl`), streamed.
      tags:
      - corrections
  /v1/rovers/{rover}/corrections/field.svg:
    get:
      operationId: field_svg
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: '`X,Y,Z` in metres: only vectors anchored within `radius_m` of it.'
        in: query
        name: near
        required: false
        schema:
          type: string
      - description: Radius for `near`, metres (required with it).
        in: query
        name: radius_m
        required: false
        schema:
          format: double
          type: number
      - description: First sol, inclusive.
        in: query
        name: sol_min
        required: false
        schema:
          format: int64
          type: integer
      - description: Last sol, inclusive.
        in: query
        name: sol_max
        required: false
        schema:
          format: int64
          type: integer
      - description: Page size, 1–1000 (default 100).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      - description: Only vectors that may be applied.
        in: query
        name: accepted_only
        required: false
        schema:
          type: boolean
      - description: |-
          `json` (default: one page), or an export of the whole filtered history from
          `cursor` on: `csv` (as `Accept: text/csv` asks) or `jsonl` (one JSON object a
          line). An export takes no `limit`.
        in: query
        name: format
        required: false
        schema:
          type: string
      responses:
        '200':
          content:
            image/svg+xml:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        The stored correction field, from above and from the side, arrows coloured by sol:
        every vector the history query picks from `cursor` on (up to `limit` when given, and at
        most 20,000).
      tags:
      - reports
  /v1/rovers/{rover}/identifications:
    get:
      operationId: list_identifications
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: At most this many (1 to 50; default 50).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          maximum: 50
          minimum: 1
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IdentificationList'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: A rover's identifications, by id.
      tags:
      - identifications
    post:
      operationId: create_identification
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/IdentificationRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IdentificationResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Fit the rover's current arm model and/or stereo pair to its accepted point sightings
        (regularized Levenberg–Marquardt toward the nominal models), and store the result:
        every parameter's delta with its standard error, the combinations the data cannot
        separate, the residual before and after and on sols left out, and the field-shape
        diagnosis.
      tags:
      - identifications
  /v1/rovers/{rover}/identifications/{id}:
    get:
      operationId: get_identification
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: Identification id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IdentificationResponse'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One identification.
      tags:
      - identifications
  /v1/rovers/{rover}/identifications/{id}/propose:
    post:
      operationId: propose
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: Identification id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ActorRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelProposalList'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Propose the adjusted models of an identification as new model versions (one proposal
        per model it adjusted). They become versions, and current, only when a second person
        approves them.
      tags:
      - identifications
  /v1/rovers/{rover}/model-proposals/{id}/approve:
    post:
      operationId: approve_proposal
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: Proposal id
        in: path
        name: id
        required: true
        schema:
          format: int64
          type: integer
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ActorRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelProposalResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body has the wrong shape or a value out of range.
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Approve a proposed model version: it becomes the rover's newest version and current.
        The person who proposed it may not approve it (the two-person rule).
      tags:
      - identifications
  /v1/rovers/{rover}/observations:
    post:
      operationId: create_observation
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              fiducial: turret
              joints_rad:
              - 0.05
              - 0.45
              - 1.05
              - 0.05
              - 0.0
              left_pixel:
              - 503.759
              - 572.667
              right_pixel:
              - 440.874
              - 572.425
              sol: 698
              stereo_pair: front_hazcam
            schema:
              $ref: '#/components/schemas/ObservationRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationResponse'
          description: ''
          links:
            GetObservation:
              operationId: get_observation
              parameters:
                id: $response.body#/id
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Post a fiducial observation: computes `p_kin`, `p_vis`, the correction and its quality,
        tests it against its neighbours, and stores both.
      tags:
      - observations
  /v1/rovers/{rover}/observations/batch:
    post:
      operationId: create_observation_batch
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              observations:
              - fiducial: turret
                joints_rad:
                - 0.05
                - 0.45
                - 1.05
                - 0.05
                - 0.0
                left_pixel:
                - 503.759
                - 572.667
                right_pixel:
                - 440.874
                - 572.425
                sol: 698
                stereo_pair: front_hazcam
            schema:
              $ref: '#/components/schemas/ObservationBatchRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationBatchResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Post a sol's observations at once: all are stored, or none (the first invalid one is
        named in the problem's `location`).
      tags:
      - observations
  /v1/rovers/{rover}/observations/from-images:
    post:
      operationId: create_observation_from_images
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          multipart/form-data:
            schema:
              $ref: '#/components/schemas/ImageObservationForm'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ImageDetectionResponse'
          description: '`dry_run`: the detections, nothing stored'
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ImageObservationResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: '`models-changed`: a stereo pair got a new version during the request; repeat it'
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Invalid input, or `fiducial-not-found` naming the eye and the window
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Post an observation as two image products: the fiducial is found in each image where
        the arm says it is (its `appearance` in the arm model), and the observation is made
        from the found pixels. With labels, sol, joints and stereo pair come from them. With
        `dry_run=true` the detections are answered (200) and nothing is stored.
      tags:
      - observations
  /v1/rovers/{rover}/observations/from-labels:
    post:
      operationId: create_observation_from_labels
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/LabelObservationRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ObservationResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Post an observation as two image labels and the fiducial's pixels: the joints, sol
        and cameras come from the labels (their cameras must be one of the rover's current
        stereo pairs); answers as a posted observation does, with the labels' product ids.
      tags:
      - observations
  /v1/rovers/{rover}/placements:
    get:
      operationId: list_placements
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: |-
          Only this status: proposed, approved, uplinked, verified, needs_iteration,
          rejected or superseded.
        in: query
        name: status
        required: false
        schema:
          allOf:
          - $ref: '#/components/schemas/PlacementStatus'
      - description: Only this tool.
        in: query
        name: tool
        required: false
        schema:
          type: string
      - description: Planned on this sol or later (0 to 1,000,000).
        in: query
        name: sol_min
        required: false
        schema:
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      - description: Planned on this sol or earlier (0 to 1,000,000).
        in: query
        name: sol_max
        required: false
        schema:
          format: int64
          maximum: 1000000
          minimum: 0
          type: integer
      - description: Proposed by this token name.
        in: query
        name: proposed_by
        required: false
        schema:
          type: string
      - description: At most this many (1 to 100; default 50).
        in: query
        name: limit
        required: false
        schema:
          format: int64
          maximum: 100
          minimum: 1
          type: integer
      - description: '`next_cursor` of the previous page.'
        in: query
        name: cursor
        required: false
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementPage'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        A rover's placements, newest first, filtered and paged: the reviewer's queue. Check
        it before repeating a request whose answer was lost.
      tags:
      - placements
    post:
      operationId: create_placement
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              comment: ''
              max_distance_m: 0.1
              policy: nearest
              sol: 699
              target:
                azimuth_rad: 0.0
                elevation_rad: 1.5707963267948966
                position_m:
                - 1.023
                - -0.017
                - 0.345
              tool: apxs
            schema:
              $ref: '#/components/schemas/PlacementRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlacementResponse'
          description: ''
          links:
            Approve:
              operationId: approve
              parameters:
                id: $response.body#/id
              requestBody:
                comment: reviewed
                sol: 699
            GetPlacement:
              operationId: get_placement
              parameters:
                id: $response.body#/id
            Reject:
              operationId: reject
              parameters:
                id: $response.body#/id
              requestBody:
                comment: withdrawn
                sol: 699
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Plan a corrected placement for review.
      tags:
      - placements
  /v1/rovers/{rover}/reports/degradation:
    get:
      operationId: degradation
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: First sol, inclusive.
        in: query
        name: sol_min
        required: false
        schema:
          format: int64
          type: integer
      - description: Last sol, inclusive.
        in: query
        name: sol_max
        required: false
        schema:
          format: int64
          type: integer
      - description: Cell edge, metres, 0.005 to 1 (default 0.05, the store's cells).
        in: query
        name: cell_m
        required: false
        schema:
          format: double
          type: number
      - description: |-
          Alert when the recent median magnitude exceeds this, mm (default 20 or `serve`'s
          `--report-threshold-mm`).
        in: query
        name: threshold_mm
        required: false
        schema:
          format: double
          type: number
      - description: Alert when a significant trend is steeper than this, mm per 100 sols (default 2).
        in: query
        name: trend_threshold_mm_per_100_sols
        required: false
        schema:
          format: double
          type: number
      - description: Alert when a detected change shifts the magnitude by at least this, mm (default 1).
        in: query
        name: shift_threshold_mm
        required: false
        schema:
          format: double
          type: number
      - description: The recent level is the median over this many last sols (default 30).
        in: query
        name: recent_sols
        required: false
        schema:
          format: int64
          type: integer
      - description: Only vectors measured with this fiducial (tool frame).
        in: query
        name: tool
        required: false
        schema:
          type: string
      - description: Vectors of every arm-model and stereo-pair version, not only the current ones.
        in: query
        name: all_versions
        required: false
        schema:
          type: boolean
      - description: Include every vector (`series`), not only the per-sol medians.
        in: query
        name: series
        required: false
        schema:
          type: boolean
      - description: |-
          Only this cell (its key): the answer's `cells` hold it alone, and the plot shows
          it instead of the whole workspace.
        in: query
        name: cell
        required: false
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DegradationResponse'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Arm and camera degradation: per-sol medians of the correction magnitude and
        components, a Theil–Sen trend with its 95 % interval, the sol where a change began,
        and alerts, for the workspace and for each cell.
      tags:
      - reports
  /v1/rovers/{rover}/reports/degradation.svg:
    get:
      operationId: degradation_svg
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: First sol, inclusive.
        in: query
        name: sol_min
        required: false
        schema:
          format: int64
          type: integer
      - description: Last sol, inclusive.
        in: query
        name: sol_max
        required: false
        schema:
          format: int64
          type: integer
      - description: Cell edge, metres, 0.005 to 1 (default 0.05, the store's cells).
        in: query
        name: cell_m
        required: false
        schema:
          format: double
          type: number
      - description: |-
          Alert when the recent median magnitude exceeds this, mm (default 20 or `serve`'s
          `--report-threshold-mm`).
        in: query
        name: threshold_mm
        required: false
        schema:
          format: double
          type: number
      - description: Alert when a significant trend is steeper than this, mm per 100 sols (default 2).
        in: query
        name: trend_threshold_mm_per_100_sols
        required: false
        schema:
          format: double
          type: number
      - description: Alert when a detected change shifts the magnitude by at least this, mm (default 1).
        in: query
        name: shift_threshold_mm
        required: false
        schema:
          format: double
          type: number
      - description: The recent level is the median over this many last sols (default 30).
        in: query
        name: recent_sols
        required: false
        schema:
          format: int64
          type: integer
      - description: Only vectors measured with this fiducial (tool frame).
        in: query
        name: tool
        required: false
        schema:
          type: string
      - description: Vectors of every arm-model and stereo-pair version, not only the current ones.
        in: query
        name: all_versions
        required: false
        schema:
          type: boolean
      - description: Include every vector (`series`), not only the per-sol medians.
        in: query
        name: series
        required: false
        schema:
          type: boolean
      - description: |-
          Only this cell (its key): the answer's `cells` hold it alone, and the plot shows
          it instead of the whole workspace.
        in: query
        name: cell
        required: false
        schema:
          format: int64
          type: integer
      responses:
        '200':
          content:
            image/svg+xml:
              schema:
                type: string
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        The degradation report as a plot: magnitude and each component against sol, with the
        Theil–Sen line, its 95 % band and the change sol (the workspace, or `cell`).
      tags:
      - reports
  /v1/rovers/{rover}/stereo-pairs:
    post:
      operationId: add_stereo_pair
      parameters:
      - description: Rover name
        in: path
        name: rover
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/StereoPairInput'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StereoPairVersion'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Register a stereo pair, or a new version of one. Cameras are JPL text or JSON vectors.
      tags:
      - rovers
  /v1/tokens:
    get:
      operationId: list_tokens
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenList'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Every token (revoked ones too), without secrets.
      tags:
      - tokens and audit
    post:
      operationId: create_token
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              name: pat
              roles:
              - planner
            schema:
              $ref: '#/components/schemas/TokenRequest'
        required: true
      responses:
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IssuedToken'
          description: ''
          links:
            GetToken:
              operationId: get_token
              parameters:
                name: $response.body#/name
            RevokeToken:
              operationId: revoke_token
              parameters:
                name: $response.body#/name
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Make a token; its secret is in this answer only.
      tags:
      - tokens and audit
  /v1/tokens/{name}:
    get:
      operationId: get_token
      parameters:
      - description: Token name
        in: path
        name: name
        required: true
        schema:
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenInfo'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: One token by name, without its secret.
      tags:
      - tokens and audit
  /v1/tokens/{name}/revoke:
    post:
      operationId: revoke_token
      parameters:
      - description: Token name
        in: path
        name: name
        required: true
        schema:
          type: string
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TokenInfo'
          description: ''
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '404':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A value is out of range.
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: Revoke a token (within a second every request with it is refused).
      tags:
      - tokens and audit
  /v1/waypoints/check:
    post:
      operationId: waypoint_check
      parameters:
      - description: 'Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          maxLength: 255
          minLength: 1
          pattern: ^[!-~]+$
          type: string
      requestBody:
        content:
          application/json:
            example:
              consecutive: 2
              measurements:
              - position_m:
                - 0.05
                - 0.0
                - 0.0
              - position_m:
                - 0.1
                - 0.02
                - 0.0
              - position_m:
                - 0.11
                - 0.0
                - 0.0
              start_m:
              - 0.0
              - 0.0
              - 0.0
              waypoints:
              - position_m:
                - 0.1
                - 0.0
                - 0.0
            schema:
              $ref: '#/components/schemas/WaypointCheckRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/WaypointCheckResponse'
          description: ''
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not JSON.
        '401':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid bearer token (with `WWW-Authenticate: Bearer`).'
        '403':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token lacks the role, names another actor, or the two-person rule forbids the step.
        '409':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is over the size limit.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is not sent as application/json.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: ''
        '429':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The token is over its rate limit (with `Retry-After`).
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request took longer than the service's timeout.
      summary: |-
        Waypoint completion by plane crossing: each waypoint is achieved when N consecutive
        measurements have crossed the plane through it normal to its approach (`u·w ≤ 0`),
        within its rotation bound; waypoints are taken in order.
      tags:
      - geometry
security:
- bearer: []
tags:
- description: Rovers and their arm-model and stereo-pair versions.
  name: rovers
- description: 'Fiducial sightings: each becomes a correction vector.'
  name: observations
- description: 'The stored correction vectors: history, near a place, exports.'
  name: corrections
- description: 'Corrected targets and the review workflow: propose, approve, uplink, verify.'
  name: placements
- description: 'Which model is wrong: arm and camera fits, their proposals and approval.'
  name: identifications
- description: Repeated sightings of one arm pose averaged into one estimate.
  name: cached corrections
- description: Degradation reports, plots and the plan review page.
  name: reports
- description: Stateless camera, stereo, kinematics and waypoint calculations.
  name: geometry
- description: Bearer tokens and the append-only audit log (admin).
  name: tokens and audit
- description: Health, readiness and metrics.
  name: service
