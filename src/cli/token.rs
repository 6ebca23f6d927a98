//! `epec token create|list|revoke`: bearer tokens in a database file, also while the
//! service runs on it (a running service sees a change within a second).

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde_json::json;

use super::{Output, with_service};
use crate::problem::{Category, Problem};
use crate::service::auth::Roles;
use crate::store::AuditContext;

/// The token subcommands.
#[derive(Debug, Subcommand)]
pub enum TokenCommand {
    /// Make a token; prints `{"name","roles","token"}` once (the token is stored only as a
    /// hash and cannot be shown again).
    Create(CreateArgs),
    /// List the tokens (names, roles, times; never secrets).
    List(DbArgs),
    /// Revoke a token by name.
    Revoke(RevokeArgs),
}

/// The database file.
#[derive(Debug, Args)]
pub struct DbArgs {
    /// The service's SQLite database file (created if missing).
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
}

/// Arguments of `epec token create`.
#[derive(Debug, Args)]
pub struct CreateArgs {
    /// The database.
    #[command(flatten)]
    pub db: DbArgs,
    /// Unique name, the actor of everything done with the token.
    #[arg(long)]
    pub name: String,
    /// A role: viewer, planner, reviewer, operator or admin (repeat for several).
    #[arg(long = "role", required = true)]
    pub roles: Vec<String>,
    /// Print only the token and a newline, for `TOKEN=$(epec token create … --raw)`.
    #[arg(long)]
    pub raw: bool,
}

/// Arguments of `epec token revoke`.
#[derive(Debug, Args)]
pub struct RevokeArgs {
    /// The database.
    #[command(flatten)]
    pub db: DbArgs,
    /// The token's name.
    #[arg(long)]
    pub name: String,
}

/// Run a token command.
///
/// # Errors
/// Invalid input for a bad name or role; conflict for a taken name or a token already
/// revoked; not found for an unknown name.
pub fn run(command: TokenCommand) -> Result<Output, Problem> {
    match command {
        TokenCommand::Create(a) => {
            let roles = Roles::parse(&a.roles)?;
            let audit = AuditContext::cli("token.create", &format!("/v1/tokens/{}", a.name));
            let t = with_service(&a.db.db, async |s| {
                s.create_token(&a.name, &roles, Some(&audit)).await
            })?;
            if a.raw {
                let mut out = std::io::stdout().lock();
                return writeln!(out, "{}", t.token)
                    .map(|()| Output::Done)
                    .map_err(|e| {
                        Problem::new(Category::Internal, "io", "Output failed", e.to_string())
                    });
            }
            Ok(Output::Json(json!({
                "name": t.name,
                "roles": t.roles.names(),
                "token": t.token,
                "created_at": t.created_at,
            })))
        }
        TokenCommand::List(a) => {
            // Listing names every holder: a read worth a row, like the admin route's.
            let audit = AuditContext::cli("token.list", "/v1/tokens");
            let items = with_service(&a.db, async |s| {
                let items = s.list_tokens().await?;
                s.audit(audit.row(None)).await?;
                Ok(items)
            })?;
            Ok(Output::Json(json!({
                "items": items.into_iter().map(|t| json!({
                    "name": t.name,
                    "roles": t.roles,
                    "created_at": t.created_at,
                    "revoked_at": t.revoked_at,
                })).collect::<Vec<_>>()
            })))
        }
        TokenCommand::Revoke(a) => {
            let audit = AuditContext::cli("token.revoke", &format!("/v1/tokens/{}", a.name));
            let t = with_service(&a.db.db, async |s| {
                s.revoke_token(&a.name, Some(&audit)).await
            })?;
            Ok(Output::Json(json!({
                "name": t.name,
                "roles": t.roles,
                "created_at": t.created_at,
                "revoked_at": t.revoked_at,
            })))
        }
    }
}
