//! The OpenAI-compatible backend: one Chat Completions request per camera, sent concurrently.
//!
//! Works with OpenAI (`https://api.openai.com/v1`, GPT-4.1 by default, as in the paper) and
//! with local servers that speak the same protocol: Ollama (`http://localhost:11434/v1`),
//! vLLM (`http://localhost:8000/v1`), llama.cpp's `llama-server` (`http://localhost:8080/v1`)
//! and LM Studio (`http://localhost:1234/v1`), each with a vision model.
//!
//! Each request carries the paper's prompt with the label list and the camera's image as a
//! base64 data URL, and asks for structured output: `response_format` with a JSON schema
//! whose items are the label enum. Servers that ignore the schema are parsed robustly
//! ([`super::parse`]), names are matched to labels ([`super::matching`]). With
//! `--vlm-extents` the prompt gains one instruction ([`super::prompt::EXTENT_INSTRUCTION`])
//! and the schema's items become `{"label", "extent": [u0, u1]}`; each extent goes with its
//! label ([`super::located`]). 429 and 5xx answers,
//! timeouts and connection errors are retried with exponential backoff, honouring
//! `Retry-After`. The API key goes only into the `Authorization` header (marked sensitive);
//! it is never logged, and every message derived from a response is redacted.

use super::cache::{AnswerCache, CacheKey, CachedAnswer};
use super::images::{self, UploadImage};
use super::matching::LabelMatcher;
use super::parse::{self, AnswerFormat};
use super::{
    BoxFuture, CameraRecognition, OpenAiConfig, Recognition, RecognitionRequest, Recognizer,
    Structured, TokenUsage, VlmError, VlmResult,
};
use reqwest::StatusCode;
use reqwest::header::{AUTHORIZATION, HeaderMap, HeaderValue};
use serde_json::{Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub struct OpenAiRecognizer {
    cfg: OpenAiConfig,
    client: reqwest::Client,
    cache: Option<AnswerCache>,
    max_image_bytes: usize,
    max_image_side: u32,
    /// Cleared when the server rejected `response_format` (Structured::Auto).
    structured_ok: Arc<AtomicBool>,
}

/// One camera's call result before matching.
struct Answer {
    raw: String,
    usage: Option<TokenUsage>,
    latency_ms: f64,
    notes: Vec<String>,
}

impl OpenAiRecognizer {
    pub fn new(
        cfg: OpenAiConfig,
        cache: Option<AnswerCache>,
        max_image_bytes: usize,
        max_image_side: u32,
    ) -> VlmResult<OpenAiRecognizer> {
        let url = cfg.base_url.trim();
        if !(url.starts_with("http://") || url.starts_with("https://")) {
            return Err(VlmError::Config(format!(
                "--vlm-url / VLGLOC_VLM_URL: {url:?} is not an http(s) URL (e.g. https://api.openai.com/v1 or http://localhost:11434/v1)"
            )));
        }
        if cfg.model.trim().is_empty() {
            return Err(VlmError::Config(
                "--vlm-model / VLGLOC_VLM_MODEL: the model name is empty".into(),
            ));
        }
        if cfg.max_concurrency == 0 {
            return Err(VlmError::Config(
                "--vlm-concurrency must be at least 1".into(),
            ));
        }
        if cfg.timeout.is_zero() {
            return Err(VlmError::Config("--vlm-timeout must be positive".into()));
        }
        if !(1..=100).contains(&cfg.jpeg_quality) {
            return Err(VlmError::Config(format!(
                "--vlm-jpeg-quality must be 1..=100, got {}",
                cfg.jpeg_quality
            )));
        }
        if cfg.api_key.is_none() && cfg.is_openai_cloud() {
            return Err(VlmError::Config(format!(
                "no API key for {}: set {} (or name another variable with --vlm-key-env); a local server (--vlm-url http://localhost:11434/v1) needs none",
                cfg.base_url, cfg.key_env
            )));
        }
        let mut headers = HeaderMap::new();
        if let Some(key) = &cfg.api_key {
            let mut v =
                HeaderValue::from_str(&format!("Bearer {}", key.expose())).map_err(|_| {
                    VlmError::Config(format!(
                        "the API key in {} contains characters that cannot go in an HTTP header",
                        cfg.key_env
                    ))
                })?;
            v.set_sensitive(true);
            headers.insert(AUTHORIZATION, v);
        }
        let client = reqwest::Client::builder()
            .default_headers(headers)
            .timeout(cfg.timeout)
            .connect_timeout(cfg.timeout.min(Duration::from_secs(15)))
            .user_agent(concat!("vlgloc/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| VlmError::Config(format!("cannot build the HTTP client: {e}")))?;
        Ok(OpenAiRecognizer {
            structured_ok: Arc::new(AtomicBool::new(cfg.structured != Structured::Off)),
            cfg,
            client,
            cache,
            max_image_bytes,
            max_image_side,
        })
    }

    pub fn endpoint(&self) -> String {
        format!(
            "{}/chat/completions",
            self.cfg.base_url.trim().trim_end_matches('/')
        )
    }

    /// Redact the key from a message.
    fn redact(&self, s: &str) -> String {
        match &self.cfg.api_key {
            Some(k) => k.redact(s),
            None => s.to_string(),
        }
    }

    fn settings(&self, structured: bool) -> Value {
        json!({
            "detail": self.cfg.detail,
            "structured": structured,
            "temperature": self.cfg.temperature,
            "max_tokens": self.cfg.max_tokens,
        })
    }

    /// The request body for one image.
    pub fn request_body(
        &self,
        prompt: &str,
        labels: &[String],
        image: &UploadImage,
        structured: bool,
    ) -> Value {
        let mut image_url = json!({"url": image.data_url()});
        if let Some(d) = self.cfg.detail {
            image_url["detail"] = json!(d);
        }
        let mut body = json!({
            "model": self.cfg.model,
            "messages": [{
                "role": "user",
                "content": [
                    {"type": "text", "text": prompt},
                    {"type": "image_url", "image_url": image_url},
                ],
            }],
        });
        if let Some(t) = self.cfg.temperature {
            body["temperature"] = json!(t);
        }
        if let Some(m) = self.cfg.max_tokens {
            body["max_tokens"] = json!(m);
        }
        if structured {
            body["response_format"] = if self.cfg.extents {
                parse::response_format_with_extents(labels)
            } else {
                parse::response_format(labels)
            };
        }
        body
    }

    async fn recognize_all(&self, req: &RecognitionRequest) -> VlmResult<Recognition> {
        let t0 = Instant::now();
        req.check_image_count()?;
        if req.labels.is_empty() {
            return Err(VlmError::Config(
                "no labels to ask about (the map has none, or all are excluded)".into(),
            ));
        }
        // Every image is checked and prepared before any request goes out.
        let mut uploads = Vec::with_capacity(req.images.len());
        for (i, img) in req.images.iter().enumerate() {
            let cam = req.camera_name(i);
            let checked = images::check(img, &cam, self.max_image_bytes, self.max_image_side)?;
            uploads.push(images::for_upload(
                img,
                &cam,
                &checked,
                self.cfg.max_side,
                self.cfg.jpeg_quality,
            )?);
        }
        let prompt = if self.cfg.extents {
            super::prompt::prompt_with_extents(&req.labels)
        } else {
            super::prompt(&req.labels)
        };
        let deadline = t0 + self.cfg.deadline;
        let semaphore = Arc::new(tokio::sync::Semaphore::new(self.cfg.max_concurrency));
        let mut calls = Vec::with_capacity(uploads.len());
        for (i, upload) in uploads.iter().enumerate() {
            let cam = req.camera_name(i);
            let sem = semaphore.clone();
            let prompt = prompt.as_str();
            calls.push(async move {
                let _permit = sem.acquire_owned().await.expect("semaphore open");
                self.answer(&cam, prompt, &req.labels, upload, deadline)
                    .await
            });
        }
        // One deadline for the whole recognition: every camera, attempt and backoff.
        let answers =
            match tokio::time::timeout_at(deadline.into(), futures_util::future::join_all(calls))
                .await
            {
                Ok(a) => a,
                Err(_) => {
                    return Err(VlmError::Deadline {
                        camera: "all cameras".into(),
                        deadline_s: self.cfg.deadline.as_secs_f64(),
                    });
                }
            };
        let matcher = LabelMatcher::new(&req.labels, &req.excluded);
        let mut cameras = Vec::with_capacity(answers.len());
        for (i, a) in answers.into_iter().enumerate() {
            let (answer, cached) = a?;
            cameras.push(to_camera(&req.camera_name(i), answer, cached, &matcher));
        }
        Ok(Recognition {
            backend: "openai".into(),
            model: Some(self.cfg.model.clone()),
            cameras,
            latency_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// One camera's answer, from the cache or the endpoint; the flag says it was cached.
    async fn answer(
        &self,
        camera: &str,
        prompt: &str,
        labels: &[String],
        image: &UploadImage,
        deadline: Instant,
    ) -> VlmResult<(Answer, bool)> {
        let t0 = Instant::now();
        let structured = self.structured_ok.load(Ordering::Relaxed);
        let base = self.cfg.base_url.trim().trim_end_matches('/').to_string();
        let key_for = |structured: bool| {
            CacheKey {
                backend: "openai",
                endpoint: &base,
                model: &self.cfg.model,
                prompt,
                labels,
                image_sha256: &image.sha256,
                settings: self.settings(structured),
            }
            .digest()
        };
        if let Some(cache) = &self.cache
            && let Some(hit) = cache.get(&key_for(structured))
        {
            tracing::debug!("{camera}: answer from the cache");
            return Ok((
                Answer {
                    raw: hit.raw,
                    usage: hit.usage,
                    latency_ms: t0.elapsed().as_secs_f64() * 1e3,
                    notes: hit.notes,
                },
                true,
            ));
        }
        let (answer, structured_used) = self
            .call(camera, prompt, labels, image, structured, deadline)
            .await?;
        if let Some(cache) = &self.cache {
            cache.put(
                &key_for(structured_used),
                &CachedAnswer {
                    raw: answer.raw.clone(),
                    usage: answer.usage,
                    latency_ms: answer.latency_ms,
                    backend: "openai".into(),
                    model: self.cfg.model.clone(),
                    notes: answer.notes.clone(),
                    words: vec![],
                },
            );
        }
        Ok((answer, false))
    }

    /// POST with retries. Returns the answer and whether the schema was sent.
    async fn call(
        &self,
        camera: &str,
        prompt: &str,
        labels: &[String],
        image: &UploadImage,
        mut structured: bool,
        deadline: Instant,
    ) -> VlmResult<(Answer, bool)> {
        let url = self.endpoint();
        let t0 = Instant::now();
        let notes = vec![];
        let mut attempt: u32 = 0;
        let mut schema_fallback_done = false;
        loop {
            attempt += 1;
            let remaining = deadline.saturating_duration_since(Instant::now());
            if remaining.is_zero() {
                return Err(VlmError::Deadline {
                    camera: camera.to_string(),
                    deadline_s: self.cfg.deadline.as_secs_f64(),
                });
            }
            let body = self.request_body(prompt, labels, image, structured);
            tracing::debug!(
                "{camera}: POST {url} (model {}, attempt {attempt}, {} image bytes)",
                self.cfg.model,
                image.bytes.len()
            );
            let sent = self
                .client
                .post(&url)
                .timeout(self.cfg.timeout.min(remaining))
                .json(&body)
                .send()
                .await;
            let retry_in: Duration;
            let failure: VlmError;
            match sent {
                Err(e) => {
                    let (f, retryable) = self.send_failure(camera, &url, &e, attempt);
                    if !retryable {
                        return Err(f);
                    }
                    failure = f;
                    retry_in = self.backoff(attempt);
                }
                Ok(resp) => {
                    let status = resp.status();
                    let headers = resp.headers().clone();
                    let Some(text) = self
                        .read_body(resp, camera, &url, attempt, deadline)
                        .await?
                    else {
                        continue;
                    };
                    if status.is_success() {
                        return self.answered(camera, &text, structured, notes, t0);
                    }
                    let snippet = self.redact(&error_snippet(&text));
                    if status == StatusCode::BAD_REQUEST
                        && structured
                        && self.cfg.structured == Structured::Auto
                        && !schema_fallback_done
                        && mentions_response_format(&text)
                    {
                        tracing::warn!(
                            "{camera}: the server rejected response_format ({snippet}); asking without the JSON schema"
                        );
                        self.structured_ok.store(false, Ordering::Relaxed);
                        structured = false;
                        schema_fallback_done = true;
                        attempt -= 1;
                        continue;
                    }
                    let retryable =
                        status == StatusCode::TOO_MANY_REQUESTS || status.is_server_error();
                    failure = self.http_failure(camera, &url, status, attempt, &snippet);
                    if !retryable {
                        return Err(failure);
                    }
                    retry_in = retry_after(&headers)
                        .map(|d| d.min(self.cfg.max_backoff.max(Duration::from_secs(1)) * 4))
                        .unwrap_or_else(|| self.backoff(attempt));
                }
            }
            self.wait_to_retry(camera, attempt, deadline, failure, retry_in)
                .await?;
        }
    }

    /// The failure of a request that got no response, and whether another attempt may help
    /// (a timeout, or the connection or the request failing).
    fn send_failure(
        &self,
        camera: &str,
        url: &str,
        e: &reqwest::Error,
        attempt: u32,
    ) -> (VlmError, bool) {
        if e.is_timeout() {
            let failure = VlmError::Timeout {
                camera: camera.to_string(),
                timeout_s: self.cfg.timeout.as_secs_f64(),
                attempts: attempt,
            };
            return (failure, true);
        }
        let failure = VlmError::Request {
            camera: camera.to_string(),
            status: None,
            detail: self.redact(&format!("cannot reach {url}: {}", error_chain(e))),
        };
        (failure, e.is_connect() || e.is_request())
    }

    /// The answer in a successful response's `text` (asked with the schema when
    /// `structured`), `t0` after the first attempt began.
    fn answered(
        &self,
        camera: &str,
        text: &str,
        structured: bool,
        mut notes: Vec<String>,
        t0: Instant,
    ) -> VlmResult<(Answer, bool)> {
        let (raw, usage) = self.read_completion(camera, text)?;
        if !structured && self.cfg.structured != Structured::Off {
            notes.push("the server rejected response_format; asked without the JSON schema".into());
        }
        Ok((
            Answer {
                raw,
                usage,
                latency_ms: t0.elapsed().as_secs_f64() * 1e3,
                notes,
            },
            structured,
        ))
    }

    /// The body of a response, at most [`MAX_RESPONSE_BYTES`]; `None` when reading it timed
    /// out and, after the backoff, another attempt may follow.
    async fn read_body(
        &self,
        resp: reqwest::Response,
        camera: &str,
        url: &str,
        attempt: u32,
        deadline: Instant,
    ) -> VlmResult<Option<String>> {
        let status = resp.status();
        match read_limited(resp, MAX_RESPONSE_BYTES).await {
            Ok(t) => Ok(Some(t)),
            Err(e) if e.is_timeout() => {
                let f = VlmError::Timeout {
                    camera: camera.to_string(),
                    timeout_s: self.cfg.timeout.as_secs_f64(),
                    attempts: attempt,
                };
                let wait = self.backoff(attempt);
                if attempt > self.cfg.retries || !self.time_left(deadline, wait) {
                    return Err(f);
                }
                tokio::time::sleep(wait).await;
                Ok(None)
            }
            Err(e) => Err(VlmError::Request {
                camera: camera.to_string(),
                status: Some(status.as_u16()),
                detail: self.redact(&format!("reading the response of {url}: {e}")),
            }),
        }
    }

    /// The failure of an HTTP error answer, with a hint for the usual causes.
    fn http_failure(
        &self,
        camera: &str,
        url: &str,
        status: StatusCode,
        attempt: u32,
        snippet: &str,
    ) -> VlmError {
        let hint = match status.as_u16() {
            401 | 403 => format!(" (check the API key in {})", self.cfg.key_env),
            404 => format!(
                " (is the base URL right, and does the server have model {:?}?)",
                self.cfg.model
            ),
            _ => String::new(),
        };
        VlmError::Request {
            camera: camera.to_string(),
            status: Some(status.as_u16()),
            detail: format!(
                "{url} answered HTTP {}{hint} after {attempt} attempt(s): {snippet}",
                status.as_u16()
            ),
        }
    }

    /// Wait `retry_in` before the next attempt, or give up with `failure`: after the last
    /// retry, or when the wait would pass the recognition deadline.
    async fn wait_to_retry(
        &self,
        camera: &str,
        attempt: u32,
        deadline: Instant,
        failure: VlmError,
        retry_in: Duration,
    ) -> VlmResult<()> {
        if attempt > self.cfg.retries {
            return Err(failure);
        }
        if !self.time_left(deadline, retry_in) {
            tracing::warn!(
                "{camera}: attempt {attempt} failed ({}); no retry: the recognition deadline ({} s, --vlm-deadline) comes first",
                self.redact(&failure.to_string()),
                self.cfg.deadline.as_secs_f64()
            );
            return Err(failure);
        }
        tracing::warn!(
            "{camera}: attempt {attempt} failed ({}); retrying in {:.2} s",
            self.redact(&failure.to_string()),
            retry_in.as_secs_f64()
        );
        tokio::time::sleep(retry_in).await;
        Ok(())
    }

    /// base · 2^(attempt−1), capped: the longest wait before attempt `attempt + 1`.
    fn backoff_cap(&self, attempt: u32) -> Duration {
        let factor = 2u32.saturating_pow(attempt.saturating_sub(1).min(16));
        (self.cfg.backoff * factor).min(self.cfg.max_backoff)
    }

    /// The wait before attempt `attempt + 1`: a random time in [cap/2, cap] ("equal
    /// jitter"), so that the cameras' requests, which fail together, do not retry in
    /// lockstep.
    fn backoff(&self, attempt: u32) -> Duration {
        let cap = self.backoff_cap(attempt);
        cap.mul_f64(0.5 + 0.5 * rand::random::<f64>())
    }

    /// Whether waiting `wait` still leaves time before `deadline` for another attempt.
    fn time_left(&self, deadline: Instant, wait: Duration) -> bool {
        Instant::now() + wait < deadline
    }

    /// The answer text and usage of a Chat Completions response.
    fn read_completion(&self, camera: &str, text: &str) -> VlmResult<(String, Option<TokenUsage>)> {
        let bad = |detail: String| VlmError::Response {
            camera: camera.to_string(),
            detail: self.redact(&detail),
        };
        let v: Value = serde_json::from_str(text).map_err(|e| {
            bad(format!(
                "the response is not Chat Completions JSON ({e}): {}",
                error_snippet(text)
            ))
        })?;
        let message = v
            .get("choices")
            .and_then(|c| c.get(0))
            .and_then(|c| c.get("message"))
            .ok_or_else(|| {
                bad(format!(
                    "the response has no choices[0].message: {}",
                    error_snippet(text)
                ))
            })?;
        if let Some(r) = message.get("refusal").and_then(Value::as_str)
            && !r.trim().is_empty()
        {
            return Err(bad(format!("the model refused: {r}")));
        }
        let content = match message.get("content") {
            None | Some(Value::Null) => String::new(),
            Some(Value::String(s)) => s.clone(),
            // Content parts: [{"type": "text", "text": "..."}].
            Some(Value::Array(parts)) => parts
                .iter()
                .filter_map(|p| p.get("text").and_then(Value::as_str))
                .collect::<Vec<_>>()
                .join("\n"),
            Some(other) => {
                return Err(bad(format!(
                    "choices[0].message.content is neither text nor parts: {other}"
                )));
            }
        };
        let usage = v.get("usage").and_then(|u| {
            let n = |k: &str| u.get(k).and_then(Value::as_u64);
            let (p, c) = (n("prompt_tokens")?, n("completion_tokens").unwrap_or(0));
            Some(TokenUsage {
                prompt_tokens: p,
                completion_tokens: c,
                total_tokens: n("total_tokens").unwrap_or(p + c),
            })
        });
        Ok((content, usage))
    }
}

fn to_camera(camera: &str, a: Answer, cached: bool, matcher: &LabelMatcher) -> CameraRecognition {
    let parsed = parse::parse_answer(&a.raw);
    let mut notes = a.notes;
    match parsed.format {
        AnswerFormat::Schema => {}
        AnswerFormat::Empty if a.raw.trim().is_empty() => {
            notes.push("empty answer: read as no objects visible".into())
        }
        AnswerFormat::Empty => {}
        AnswerFormat::Json => {
            notes.push("the answer was not the requested JSON object; read JSON found in it".into())
        }
        AnswerFormat::BrokenJson => {
            notes.push("the answer was malformed JSON; read its quoted strings".into())
        }
        AnswerFormat::Text => {
            notes.push("the answer was not JSON; read it as a list of names".into())
        }
    }
    let m = matcher.match_all(&parsed.names);
    let located = super::located::locate(camera, &parsed.names, &parsed.extents, matcher);
    notes.extend(located.notes);
    if !m.unmatched.is_empty() {
        tracing::warn!(
            "{camera}: names that are not map labels: {}",
            m.unmatched.join(", ")
        );
    }
    CameraRecognition {
        camera: camera.to_string(),
        labels: m.labels,
        unmatched: m.unmatched,
        excluded: m.excluded,
        corrections: m.corrections,
        extents: located.extents,
        unlocated: located.unlocated,
        raw: a.raw,
        latency_ms: a.latency_ms,
        usage: a.usage,
        cached,
        notes,
    }
}

impl Recognizer for OpenAiRecognizer {
    fn backend(&self) -> &'static str {
        "openai"
    }

    fn recognize<'a>(
        &'a self,
        request: &'a RecognitionRequest,
    ) -> BoxFuture<'a, VlmResult<Recognition>> {
        Box::pin(self.recognize_all(request))
    }
}

/// `Retry-After` (delta seconds or an HTTP date) or `retry-after-ms`.
pub fn retry_after(headers: &reqwest::header::HeaderMap) -> Option<Duration> {
    if let Some(ms) = headers
        .get("retry-after-ms")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v >= 0.0)
    {
        return Some(Duration::from_secs_f64(ms / 1e3));
    }
    let v = headers
        .get(reqwest::header::RETRY_AFTER)?
        .to_str()
        .ok()?
        .trim();
    if let Ok(s) = v.parse::<f64>() {
        return (s.is_finite() && s >= 0.0).then(|| Duration::from_secs_f64(s));
    }
    let when = parse_http_date(v)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_secs() as i64;
    Some(Duration::from_secs((when - now).max(0) as u64))
}

/// An HTTP-date in any of the three formats RFC 9110 §5.6.7 requires recipients to accept
/// (IMF-fixdate, RFC 850, asctime) to Unix seconds.
pub fn parse_http_date(s: &str) -> Option<i64> {
    let t = httpdate::parse_http_date(s.trim()).ok()?;
    Some(match t.duration_since(std::time::UNIX_EPOCH) {
        Ok(d) => d.as_secs() as i64,
        Err(e) => -(e.duration().as_secs() as i64),
    })
}

fn mentions_response_format(body: &str) -> bool {
    let b = body.to_lowercase();
    b.contains("response_format") || b.contains("json_schema") || b.contains("structured output")
}

/// The error message of an error body, or its first 300 characters.
fn error_snippet(text: &str) -> String {
    if let Ok(v) = serde_json::from_str::<Value>(text)
        && let Some(m) = v
            .get("error")
            .and_then(|e| e.get("message").or(Some(e)))
            .and_then(Value::as_str)
    {
        return m.chars().take(300).collect();
    }
    let t: String = text.trim().chars().take(300).collect();
    if t.is_empty() {
        "(empty body)".into()
    } else {
        t
    }
}

/// Responses longer than this are refused (an answer is a few hundred tokens).
const MAX_RESPONSE_BYTES: usize = 4 << 20;

/// The body as text, at most `max` bytes.
async fn read_limited(mut resp: reqwest::Response, max: usize) -> reqwest::Result<String> {
    let mut bytes = Vec::new();
    while let Some(chunk) = resp.chunk().await? {
        let room = max.saturating_sub(bytes.len());
        bytes.extend_from_slice(&chunk[..chunk.len().min(room)]);
        if chunk.len() > room {
            break;
        }
    }
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(inner) = src {
        s.push_str(": ");
        s.push_str(&inner.to_string());
        src = inner.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn http_dates() {
        for date in [
            "Sun, 06 Nov 1994 08:49:37 GMT",
            "Sunday, 06-Nov-94 08:49:37 GMT",
            "Sun Nov  6 08:49:37 1994",
        ] {
            assert_eq!(parse_http_date(date), Some(784111777), "{date}");
        }
        assert_eq!(parse_http_date("soon"), None);
    }

    #[test]
    fn backoff_doubles_caps_and_jitters() {
        let r = OpenAiRecognizer::new(
            OpenAiConfig {
                base_url: "http://127.0.0.1:9/v1".into(),
                backoff: Duration::from_millis(100),
                max_backoff: Duration::from_millis(350),
                ..Default::default()
            },
            None,
            1 << 20,
            4096,
        )
        .unwrap();
        assert_eq!(r.backoff_cap(1), Duration::from_millis(100));
        assert_eq!(r.backoff_cap(2), Duration::from_millis(200));
        assert_eq!(r.backoff_cap(3), Duration::from_millis(350));
        let waits: Vec<Duration> = (0..20).map(|_| r.backoff(2)).collect();
        assert!(
            waits
                .iter()
                .all(|w| *w >= Duration::from_millis(100) && *w <= Duration::from_millis(200)),
            "{waits:?}"
        );
        assert!(
            waits.iter().any(|w| *w != waits[0]),
            "three cameras failing together do not retry in lockstep: {waits:?}"
        );
        assert_eq!(r.endpoint(), "http://127.0.0.1:9/v1/chat/completions");
    }
}
