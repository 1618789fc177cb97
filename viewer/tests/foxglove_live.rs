//! `--foxglove`: the log's channels served live over Foxglove's WebSocket protocol, checked with
//! a WebSocket client that speaks the protocol as the Foxglove app does (subprotocol
//! `foxglove.sdk.v1`: `serverInfo`, `advertise`, `subscribe`, binary `messageData` frames) and
//! decodes the messages with prost. Plain `cargo test`, no GPU, a few seconds.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use base64::Engine;
use prost::Message as _;
use quadwalk_core::{Body, Command, RobotConfig, Steering};
use quadwalk_log::live::LiveServer;
use quadwalk_log::proto::JointCommands;
use quadwalk_log::{
    EventLevel, FrameTransforms, LogReader, Recorder, RobotDescription, RobotInfo, channels,
};
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpStream};
use std::process::{Command as Process, Stdio};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// What a channel advertisement says.
#[derive(Clone, Debug, PartialEq)]
struct Advertised {
    id: u64,
    topic: String,
    encoding: String,
    schema_name: String,
    schema_encoding: String,
    schema: Vec<u8>,
}

/// One `messageData` frame.
#[derive(Clone, Debug)]
struct Received {
    topic: String,
    log_time: u64,
    payload: Vec<u8>,
}

/// A Foxglove WebSocket client.
struct Client {
    ws: WebSocket<TcpStream>,
    server_name: Option<String>,
    channels: BTreeMap<String, Advertised>,
    /// Subscription id → topic.
    subscriptions: HashMap<u32, String>,
    closed: bool,
}

impl Client {
    fn connect(addr: SocketAddr) -> Client {
        let stream = TcpStream::connect(addr).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut request = format!("ws://{addr}").into_client_request().unwrap();
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (ws, response) = tungstenite::client(request, stream).unwrap();
        assert_eq!(
            response.headers()["Sec-WebSocket-Protocol"],
            "foxglove.sdk.v1"
        );
        Client {
            ws,
            server_name: None,
            channels: BTreeMap::new(),
            subscriptions: HashMap::new(),
            closed: false,
        }
    }

    /// Reads one frame (`None`: nothing within the read timeout, or the connection closed).
    fn read(&mut self) -> Option<Received> {
        if self.closed {
            return None;
        }
        let message = match self.ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return None;
            }
            Err(_) => {
                self.closed = true;
                return None;
            }
        };
        match message {
            Message::Text(text) => {
                self.on_json(&serde_json::from_str(text.as_str()).unwrap());
                None
            }
            Message::Binary(data) => {
                assert_eq!(data[0], 1, "opcode messageData");
                let subscription = u32::from_le_bytes(data[1..5].try_into().unwrap());
                let log_time = u64::from_le_bytes(data[5..13].try_into().unwrap());
                Some(Received {
                    topic: self.subscriptions[&subscription].clone(),
                    log_time,
                    payload: data[13..].to_vec(),
                })
            }
            Message::Close(_) => {
                self.closed = true;
                None
            }
            _ => None,
        }
    }

    fn on_json(&mut self, json: &serde_json::Value) {
        match json["op"].as_str() {
            Some("serverInfo") => self.server_name = json["name"].as_str().map(str::to_owned),
            Some("advertise") => {
                for c in json["channels"].as_array().unwrap() {
                    let text = |key: &str| c[key].as_str().unwrap_or_default().to_owned();
                    // Binary schemas are base64, text ones (ros2msg, jsonschema) as they are.
                    let schema = match text("schemaEncoding").as_str() {
                        "protobuf" | "flatbuffer" => base64::engine::general_purpose::STANDARD
                            .decode(text("schema"))
                            .unwrap(),
                        _ => text("schema").into_bytes(),
                    };
                    let advertised = Advertised {
                        id: c["id"].as_u64().unwrap(),
                        topic: text("topic"),
                        encoding: text("encoding"),
                        schema_name: text("schemaName"),
                        schema_encoding: text("schemaEncoding"),
                        schema,
                    };
                    self.channels.insert(advertised.topic.clone(), advertised);
                }
            }
            _ => {}
        }
    }

    /// Reads until every channel of the log is advertised.
    fn wait_for_channels(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(5);
        while self.channels.len() < channels::CHANNELS.len() {
            assert!(Instant::now() < deadline, "advertised: {:?}", self.channels);
            self.read();
        }
    }

    /// Subscribes to `topics`, in this order.
    fn subscribe(&mut self, topics: &[&str]) {
        let mut subscriptions = Vec::new();
        for (i, topic) in topics.iter().enumerate() {
            let id = 100 + i as u32;
            let channel = &self.channels[*topic];
            subscriptions.push(serde_json::json!({"id": id, "channelId": channel.id}));
            self.subscriptions.insert(id, (*topic).to_owned());
        }
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
        self.ws.send(Message::text(msg.to_string())).unwrap();
    }

    /// Reads until `done` says so (or the deadline), returning every message received.
    fn read_until(
        &mut self,
        within: Duration,
        mut done: impl FnMut(&[Received]) -> bool,
    ) -> Vec<Received> {
        let deadline = Instant::now() + within;
        let mut got = Vec::new();
        while !done(&got) && Instant::now() < deadline && !self.closed {
            if let Some(m) = self.read() {
                got.push(m);
            }
        }
        got
    }
}

fn on(topic: &str, got: &[Received]) -> Vec<Received> {
    got.iter().filter(|m| m.topic == topic).cloned().collect()
}

const URDF: &str = "<robot name=\"quadwalk\"><link name=\"base_link\"/></robot>";

fn robot() -> RobotInfo<'static> {
    RobotInfo {
        name: "quadwalk-test",
        urdf: URDF,
        calibration: "",
        software_version: "test",
    }
}

fn walk() -> Command {
    Command {
        steering: Steering {
            forward: 1.0,
            ..Steering::STAND
        },
        ..Command::STAND
    }
}

/// Ticks 1..=n of a body walking forward, into both.
fn record(
    live: &mut LiveServer,
    rec: &mut Recorder,
    body: &mut Body,
    ticks: std::ops::RangeInclusive<u64>,
) {
    for tick in ticks {
        let time = tick * 10_000_000;
        if tick == 1 || tick == 75 {
            let command = if tick == 1 { Command::STAND } else { walk() };
            live.record_command(time, &command);
            rec.record_command(time, &command).unwrap();
        }
        let command = if tick < 75 { Command::STAND } else { walk() };
        let out = body.tick(0.01, &command);
        live.record_tick(time, &out);
        rec.record_tick(time, &out).unwrap();
        if tick == 80 {
            let event = (EventLevel::Warning, "test", "a test event");
            live.record_event(time, event.0, event.1, event.2);
            rec.record_event(time, event.0, event.1, event.2).unwrap();
        }
    }
}

#[test]
fn a_late_client_gets_the_logs_channels_and_bytes_and_the_urdf_it_missed() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("run.mcap");
    let config = RobotConfig::SEED;
    let mut live = LiveServer::start("127.0.0.1:0".parse().unwrap(), &robot(), &config).unwrap();
    let mut rec = Recorder::create(&mcap, &robot(), &config).unwrap();
    let mut body = Body::new(config).unwrap();
    // Half the run before anybody is connected: the URDF and /tf_static are sent then.
    record(&mut live, &mut rec, &mut body, 1..=50);

    let mut client = Client::connect(live.local_addr());
    client.wait_for_channels();
    assert_eq!(client.server_name.as_deref(), Some("quadwalk-test"));
    // Exactly the log's channels, as the recorder declares them.
    let topics: Vec<&str> = client.channels.keys().map(String::as_str).collect();
    let mut expected: Vec<&str> = channels::CHANNELS.iter().map(|c| c.topic).collect();
    expected.sort_unstable();
    assert_eq!(topics, expected);
    for spec in channels::CHANNELS {
        let c = &client.channels[spec.topic];
        assert_eq!(c.encoding, spec.message_encoding(), "{}", spec.topic);
        assert_eq!(c.schema_name, spec.schema_name, "{}", spec.topic);
        assert_eq!(c.schema_encoding, spec.schema_encoding(), "{}", spec.topic);
        assert_eq!(c.schema, spec.schema_data().as_ref(), "{}", spec.topic);
    }

    // The static channels last: once the URDF is here, every subscription is in place.
    client.subscribe(&[
        "/joint_commands",
        "/body_state",
        "/tf",
        "/command",
        "/events",
        "/tf_static",
        "/robot_description",
    ]);
    let statics = client.read_until(Duration::from_secs(5), |got| {
        !on("/robot_description", got).is_empty() && !on("/tf_static", got).is_empty()
    });
    let urdf = &on("/robot_description", &statics)[0];
    assert_eq!(RobotDescription::decode(&urdf.payload).unwrap().data, URDF);
    // Sent again at the time of the latest message.
    assert_eq!(urdf.log_time, 500_000_000);
    let tf_static = FrameTransforms::decode(on("/tf_static", &statics)[0].payload.as_slice());
    assert_eq!(tf_static.unwrap().transforms.len(), 4);
    // And the command the robot runs on (sent at tick 1), which a plot would otherwise miss
    // until the next change.
    let latched = on("/command", &statics);
    assert_eq!(latched.len(), 1);
    assert_eq!(latched[0].log_time, 500_000_000);
    let command = quadwalk_log::proto::Command::decode(latched[0].payload.as_slice()).unwrap();
    assert_eq!(Command::from(&command), Command::STAND);

    record(&mut live, &mut rec, &mut body, 51..=100);
    // /tf is the last of a tick's messages.
    let got = client.read_until(Duration::from_secs(5), |got| {
        on("/tf", got).len() == 50
            && on("/command", got).len() == 1
            && on("/events", got).len() == 1
    });
    rec.finish().unwrap();

    // What the client got is what the log holds, byte for byte, at the same log times.
    let log = LogReader::open(&mcap).unwrap();
    for spec in [
        channels::JOINT_COMMANDS,
        channels::BODY_STATE,
        channels::TF,
        channels::COMMAND,
        channels::EVENTS,
    ] {
        let logged: Vec<(u64, Vec<u8>)> = log
            .messages::<Vec<u8>>(spec)
            .map(Result::unwrap)
            .filter(|m| m.time_ns > 500_000_000)
            .map(|m| (m.time_ns, m.message))
            .collect();
        let live: Vec<(u64, Vec<u8>)> = on(spec.topic, &got)
            .into_iter()
            .map(|m| (m.log_time, m.payload))
            .collect();
        assert!(!live.is_empty(), "{}", spec.topic);
        assert_eq!(live, logged, "{}", spec.topic);
    }
    for spec in [channels::ROBOT_DESCRIPTION, channels::TF_STATIC] {
        let logged = log.messages::<Vec<u8>>(spec).next().unwrap().unwrap();
        let live = &on(spec.topic, &statics)[0];
        assert_eq!(live.payload, logged.message, "{}", spec.topic);
    }
    // And it decodes into the robot's twelve joints, tick after tick.
    for (i, m) in on("/joint_commands", &got).iter().enumerate() {
        let msg = JointCommands::decode(m.payload.as_slice()).unwrap();
        assert_eq!(msg.tick, 51 + i as u64);
        assert_eq!(msg.joints.len(), 12);
        assert_eq!(msg.joints[0].name, "lf_coax");
        assert_eq!(msg.joints[11].name, "rr_tibia");
    }
    live.stop();
    assert!(live.is_stopped());
}

const SCRIPT: &str = r#"
duration = 2.0
rate = 100
[[command]]
t = 0.0
gait = "walk"
steer = { speed = 0.2, forward = 1.0 }
"#;

#[test]
fn the_viewer_serves_a_headless_run_to_foxglove_as_it_goes() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.toml");
    std::fs::write(&script, SCRIPT).unwrap();
    let mcap = dir.path().join("out.mcap");
    let started = Instant::now();
    let mut child = Process::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args(["--headless", "--script"])
        .arg(&script)
        .arg("--mcap")
        .arg(&mcap)
        .args(["--foxglove", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    // "Foxglove: ws://127.0.0.1:PORT (open Foxglove → Open connection → Foxglove WebSocket)"
    let addr: SocketAddr = line
        .strip_prefix("Foxglove: ws://")
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("the start line: {line:?}"))
        .parse()
        .unwrap();
    assert!(line.ends_with("(open Foxglove → Open connection → Foxglove WebSocket)\n"));

    // Connected after the start (and most likely after the first tick): the URDF still comes.
    let mut client = Client::connect(addr);
    client.wait_for_channels();
    client.subscribe(&["/joint_commands", "/tf", "/tf_static", "/robot_description"]);
    // Until the run ends and the server closes the connection.
    let got = client.read_until(Duration::from_secs(8), |_| false);
    assert!(
        client.closed,
        "the server closes the connection at the end of the run"
    );
    let status = child.wait().unwrap();
    assert!(status.success());
    assert!(
        started.elapsed() >= Duration::from_secs(2),
        "at the script's pace"
    );
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    assert!(rest.contains("ran 200 of 200 ticks"), "{rest}");

    // Once (twice if the client subscribed just as the first tick sent it), always the same.
    let log = LogReader::open(&mcap).unwrap();
    for spec in [channels::ROBOT_DESCRIPTION, channels::TF_STATIC] {
        let logged = log.messages::<Vec<u8>>(spec).next().unwrap().unwrap();
        let live = on(spec.topic, &got);
        assert!(
            matches!(live.len(), 1 | 2),
            "{}: {}",
            spec.topic,
            live.len()
        );
        assert!(
            live.iter().all(|m| m.payload == logged.message),
            "{}",
            spec.topic
        );
    }
    let urdf = RobotDescription::decode(&on("/robot_description", &got)[0].payload).unwrap();
    assert!(urdf.data.contains("<robot") && urdf.data.contains("lf_coax"));
    let tf_static = FrameTransforms::decode(on("/tf_static", &got)[0].payload.as_slice());
    assert_eq!(tf_static.unwrap().transforms[0].child_frame_id, "lf_foot");

    let joints = on("/joint_commands", &got);
    assert!(joints.len() >= 100, "{} ticks received", joints.len());
    let names = [
        "lf_coax", "lf_femur", "lf_tibia", "rf_coax", "rf_femur", "rf_tibia", "lr_coax",
        "lr_femur", "lr_tibia", "rr_coax", "rr_femur", "rr_tibia",
    ];
    let logged: Vec<Vec<u8>> = log
        .messages::<Vec<u8>>(channels::JOINT_COMMANDS)
        .map(|m| m.unwrap().message)
        .collect();
    let mut previous = None;
    for m in &joints {
        let msg = JointCommands::decode(m.payload.as_slice()).unwrap();
        let got_names: Vec<&str> = msg.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(got_names, names);
        if let Some(previous) = previous {
            assert_eq!(msg.tick, previous + 1, "every tick, in order");
        }
        assert_eq!(
            m.log_time,
            msg.tick * 10_000_000,
            "log time = simulated time"
        );
        assert_eq!(
            m.payload,
            logged[msg.tick as usize - 1],
            "tick {}",
            msg.tick
        );
        previous = Some(msg.tick);
    }
    // (The server drops what is still queued when it stops: the very last ticks may not come.)
    assert!(previous > Some(150), "up to tick {previous:?}");
    let tf = on("/tf", &got);
    assert_eq!(tf.len(), joints.len());
    let last = FrameTransforms::decode(tf[tf.len() - 1].payload.as_slice()).unwrap();
    assert_eq!(last.transforms.len(), 13);
    assert_eq!(last.transforms[0].parent_frame_id, "world");
    assert_eq!(last.transforms[0].child_frame_id, "base_link");
    // The body walked forward, in Foxglove as in the log.
    assert!(last.transforms[0].translation.as_ref().unwrap().x > 0.005);
}

#[test]
fn a_foxglove_port_in_use_is_one_line_naming_the_flag_and_exit_code_2() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.toml");
    std::fs::write(&script, SCRIPT).unwrap();
    let out = Process::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args(["--headless", "--script"])
        .arg(&script)
        .arg("--mcap")
        .arg(dir.path().join("out.mcap"))
        .arg("--foxglove")
        .arg(addr.to_string())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(
        stderr,
        format!("quadwalk-viewer: --foxglove {addr}: address already in use\n")
    );
    let out = Process::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args(["--foxglove", "nowhere"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("invalid value 'nowhere' for '--foxglove"),
        "{stderr}"
    );
}
