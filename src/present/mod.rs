//! Presentation: what the API and the command line show people besides JSON. The plan
//! review page (`review`, HTML) and the SVG plots (`plots`), each rendered from data a
//! single use case of `crate::service` assembled; nothing here reads the store.

pub mod crops;
pub mod plots;
pub mod review;
