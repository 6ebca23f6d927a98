//! Tokens and the audit trail (admin).

use axum::Json;
use axum::extract::State;

use super::auth::Caller;
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery};
use super::{Created, ProblemDoc, SharedState, created};
use crate::service::auth::{Roles, TokenInfo};
use crate::wire::{
    AuditPage, AuditQueryParams, IssuedTokenDto, TokenInfoDto, TokenList, TokenRequest, audit_page,
    audit_query,
};

fn info(t: TokenInfo) -> TokenInfoDto {
    TokenInfoDto {
        name: t.name,
        roles: t.roles,
        created_at: t.created_at,
        revoked_at: t.revoked_at,
    }
}

/// Every token (revoked ones too), without secrets.
#[utoipa::path(get, path = "/v1/tokens", tag = "tokens and audit", responses((status = 200, body = TokenList)))]
pub async fn list_tokens(State(state): State<SharedState>) -> Result<Json<TokenList>, ApiError> {
    let items = state.list_tokens().await?.into_iter().map(info).collect();
    Ok(Json(TokenList { items }))
}

/// One token by name, without its secret.
#[utoipa::path(get, path = "/v1/tokens/{name}", tag = "tokens and audit", params(("name" = String, Path, description = "Token name")),
    responses((status = 200, body = TokenInfoDto), (status = 404, body = ProblemDoc)))]
pub async fn get_token(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
) -> Result<Json<TokenInfoDto>, ApiError> {
    state
        .list_tokens()
        .await?
        .into_iter()
        .find(|t| t.name == name)
        .map(|t| Json(info(t)))
        .ok_or_else(|| ApiError::not_found(format!("token {name:?} not found")))
}

/// Make a token; its secret is in this answer only.
#[utoipa::path(post, path = "/v1/tokens", tag = "tokens and audit", request_body = TokenRequest,
    responses((status = 201, body = IssuedTokenDto), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_token(
    State(state): State<SharedState>,
    caller: Caller,
    ApiJson(req): ApiJson<TokenRequest>,
) -> Result<Created<IssuedTokenDto>, ApiError> {
    let actor = caller.actor_at(None, &format!("/v1/tokens/{}", req.name))?;
    let roles = Roles::parse(&req.roles)?;
    let t = state.create_token(&req.name, &roles, actor.audit()).await?;
    let location = format!("/v1/tokens/{}", t.name);
    Ok(created(
        location,
        IssuedTokenDto {
            name: t.name,
            roles: t.roles.names().into_iter().map(str::to_string).collect(),
            token: t.token,
            created_at: t.created_at,
        },
    ))
}

/// Revoke a token (within a second every request with it is refused).
#[utoipa::path(post, path = "/v1/tokens/{name}/revoke", tag = "tokens and audit", params(("name" = String, Path, description = "Token name")),
    responses((status = 200, body = TokenInfoDto), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc)))]
pub async fn revoke_token(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
    caller: Caller,
) -> Result<Json<TokenInfoDto>, ApiError> {
    let actor = caller.actor(None)?;
    Ok(Json(info(state.revoke_token(&name, actor.audit()).await?)))
}

/// The audit trail: every mutation and every refused attempt, oldest first, filtered and
/// paged.
#[utoipa::path(get, path = "/v1/audit", tag = "tokens and audit", params(AuditQueryParams),
    responses((status = 200, body = AuditPage), (status = 422, body = ProblemDoc)))]
pub async fn audit(
    State(state): State<SharedState>,
    ApiQuery(q): ApiQuery<AuditQueryParams>,
) -> Result<Json<AuditPage>, ApiError> {
    let (rows, next) = state.audit_page(audit_query(q)?).await?;
    Ok(Json(audit_page(rows, next)))
}
