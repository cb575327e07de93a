//! ROS 2 bags in MCAP: a `.mcap` file (or a rosbag2 folder holding one), read through the
//! `mcap` crate's index (the file is memory-mapped; a bag without a summary index, such as one
//! whose recording was cut, must first be repaired with `mcap recover`).
//!
//! - Lidar: the `sensor_msgs/msg/PointCloud2` topic given ([`McapOptions::lidar_topic`]), else
//!   the bag's only one. Each message is a frame, named by its index (`000000`, ...), timed
//!   by its header stamp.
//! - Cameras: the `sensor_msgs/msg/Image` / `CompressedImage` topics given, else all of
//!   them; a camera is named after its topic's namespace (`/cam_front/image_raw` ->
//!   `cam_front`). Each frame takes the image whose header stamp is nearest its scan's,
//!   when they differ by at most [`McapOptions::max_gap_s`] (default
//!   [`DEFAULT_MAX_GAP_S`], half a 10 Hz lidar's period); otherwise the frame has no image
//!   of that camera.
//! - Calibration: per camera the first `sensor_msgs/msg/CameraInfo` of `<namespace>/camera_info`
//!   (the only CameraInfo topic when there is one camera): `K`, and the `plumb_bob` distortion
//!   `D` for the raw images; the lidar-to-camera transform from `tf2_msgs/msg/TFMessage` on
//!   `/tf_static`, chained from the point cloud's `frame_id` to the CameraInfo's.

pub mod cdr;
mod chunk;
pub mod msgs;
mod summary;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ::mcap::records::{ChunkIndex, MessageIndexEntry};
use ::mcap::{Channel, Summary};
use nalgebra::Matrix4;

use crate::error::DriveError;
use crate::frame::{Frame, ImageData, Source};
use crate::layout::{files, Layout};
use crate::Drive;

/// Bytes of a scan's or image's payload read when the bag is indexed: its ROS header (stamp
/// and frame id) with room to spare.
const HEADER_BYTES: u64 = 4096;

/// Default largest gap between a scan's stamp and its image's, seconds.
pub const DEFAULT_MAX_GAP_S: f64 = 0.05;

/// Which topics to read, and how close an image must be to its scan.
#[derive(Debug, Clone, PartialEq)]
pub struct McapOptions {
    /// The PointCloud2 topic; `None`: the bag's only one.
    pub lidar_topic: Option<String>,
    /// The image topics; `None`: every Image and CompressedImage topic.
    pub image_topics: Option<Vec<String>>,
    /// Largest stamp difference between a scan and the image matched to it, seconds.
    pub max_gap_s: f64,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            lidar_topic: None,
            image_topics: None,
            max_gap_s: DEFAULT_MAX_GAP_S,
        }
    }
}

/// Where one message is: its chunk and index entry, and its header stamp.
#[derive(Debug, Clone)]
struct MsgRef {
    chunk: usize,
    channel: u16,
    /// The message fills most of its chunk: read it by decompressing the chunk whole.
    whole: bool,
    entry: MessageIndexEntry,
    stamp_ns: u64,
}

#[derive(Debug)]
struct CameraStream {
    name: String,
    topic: String,
    compressed: bool,
    msgs: Vec<MsgRef>,
}

/// A ROS 2 bag.
pub struct McapDrive {
    bag: PathBuf,
    map: memmap2::Mmap,
    summary: Summary,
    lidar_topic: String,
    lidar: Vec<MsgRef>,
    cams: Vec<CameraStream>,
    /// Per frame, per camera of `cams`: the matched message.
    matched: Vec<Vec<Option<usize>>>,
    frames: Vec<Frame>,
    rig: calib::Rig,
    calib_desc: String,
}

impl std::fmt::Debug for McapDrive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapDrive")
            .field("bag", &self.bag)
            .field("lidar_topic", &self.lidar_topic)
            .field("frames", &self.frames.len())
            .field("cams", &self.cams)
            .finish()
    }
}

fn mcap_err(path: &Path, e: ::mcap::McapError) -> DriveError {
    DriveError::Mcap {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

fn schema<'a>(c: &'a Channel<'_>) -> &'a str {
    c.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("")
}

/// The namespace of a topic: `/cam_front/image_raw` -> `/cam_front`.
fn namespace(topic: &str) -> &str {
    topic.rsplit_once('/').map(|(ns, _)| ns).unwrap_or("")
}

/// A camera name from a topic: its namespace without slashes (the topic when it has none).
pub fn camera_name(topic: &str) -> String {
    let ns = namespace(topic);
    let base = if ns.trim_matches('/').is_empty() {
        topic
    } else {
        ns
    };
    base.trim_matches('/').replace('/', "_")
}

/// The bag file of `path`: the file itself, or the one `.mcap` in the folder.
fn bag_file(path: &Path) -> Result<PathBuf, DriveError> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    let v = files(path, |p| p.extension().is_some_and(|e| e == "mcap"));
    match v.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(DriveError::layout(path, "no .mcap file")),
        many => Err(DriveError::layout(
            path,
            format!("{} .mcap files (a split bag): open one of them", many.len()),
        )),
    }
}

impl McapDrive {
    /// Open a bag (file or rosbag2 folder).
    pub fn open(path: &Path, opts: &McapOptions) -> Result<Self, DriveError> {
        let bag = bag_file(path)?;
        let file = std::fs::File::open(&bag).map_err(|e| DriveError::io(&bag, e))?;
        // SAFETY: the map is only read; a bag changed on disk while it is open gives wrong
        // bytes (caught by the CDR and MCAP checks), as with any reader of a changing file.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| DriveError::io(&bag, e))?;
        summary::check(&map).map_err(|w| DriveError::invalid(&bag, w))?;
        let summary = Summary::read(&map)
            .map_err(|e| mcap_err(&bag, e))?
            .filter(|s| !s.chunk_indexes.is_empty())
            .ok_or_else(|| {
                DriveError::invalid(&bag, "no summary with chunk indexes (an unindexed or cut bag): repair it with `mcap recover`")
            })?;
        let mut chans: Vec<Arc<Channel<'static>>> = summary.channels.values().cloned().collect();
        chans.sort_by_key(|c| c.id);
        let of = |s: &str| {
            chans
                .iter()
                .filter(|c| schema(c) == s)
                .cloned()
                .collect::<Vec<_>>()
        };
        let clouds = of(msgs::POINTCLOUD2);
        let lidar_ch = match &opts.lidar_topic {
            Some(t) => clouds
                .iter()
                .find(|c| &c.topic == t)
                .cloned()
                .ok_or_else(|| {
                    DriveError::layout(
                        &bag,
                        format!(
                            "no PointCloud2 topic `{t}` (PointCloud2 topics: {})",
                            topics(&clouds)
                        ),
                    )
                })?,
            None => match clouds.as_slice() {
                [one] => one.clone(),
                [] => {
                    return Err(DriveError::layout(
                        &bag,
                        format!("no {} topic", msgs::POINTCLOUD2),
                    ))
                }
                _ => {
                    return Err(DriveError::layout(
                        &bag,
                        format!(
                            "several PointCloud2 topics ({}): choose one with --lidar-topic",
                            topics(&clouds)
                        ),
                    ))
                }
            },
        };
        let mut images: Vec<Arc<Channel>> = of(msgs::IMAGE);
        images.extend(of(msgs::COMPRESSED_IMAGE));
        if let Some(want) = &opts.image_topics {
            let mut picked = Vec::new();
            for t in want {
                let c = images.iter().find(|c| &c.topic == t).ok_or_else(|| {
                    DriveError::layout(
                        &bag,
                        format!(
                            "no Image or CompressedImage topic `{t}` (image topics: {})",
                            topics(&images)
                        ),
                    )
                })?;
                picked.push(c.clone());
            }
            images = picked;
        }
        let infos = of(msgs::CAMERA_INFO);
        let tfs: Vec<_> = of(msgs::TF_MESSAGE)
            .into_iter()
            .filter(|c| c.topic == "/tf_static")
            .collect();
        let mut info_of = Vec::new();
        for im in &images {
            let want = format!("{}/camera_info", namespace(&im.topic));
            let info = infos.iter().find(|c| c.topic == want).or(
                if images.len() == 1 && infos.len() == 1 {
                    infos.first()
                } else {
                    None
                },
            );
            let info = info.ok_or_else(|| {
                DriveError::layout(&bag, format!("image topic `{}` has no CameraInfo (expected `{want}`; CameraInfo topics: {})", im.topic, topics(&infos)))
            })?;
            info_of.push(info.clone());
        }
        let mut d = McapDrive {
            bag: bag.clone(),
            map,
            summary,
            lidar_topic: lidar_ch.topic.clone(),
            lidar: Vec::new(),
            cams: Vec::new(),
            matched: Vec::new(),
            frames: Vec::new(),
            rig: calib::Rig::default(),
            calib_desc: String::new(),
        };
        let index = d.index(&lidar_ch, &images, &info_of, &tfs)?;
        d.lidar = index.lidar;
        d.cams = images
            .iter()
            .zip(index.images)
            .map(|(c, msgs)| CameraStream {
                name: camera_name(&c.topic),
                topic: c.topic.clone(),
                compressed: schema(c) == msgs::COMPRESSED_IMAGE,
                msgs,
            })
            .collect();
        if d.lidar.is_empty() {
            return Err(DriveError::layout(
                &bag,
                format!("topic `{}` has no messages", d.lidar_topic),
            ));
        }
        d.rig = d.build_rig(&index.lidar_frame, &index.infos, &index.tf)?;
        d.calib_desc = format!(
            "{}: CameraInfo {}; tf_static {} -> {}",
            bag.display(),
            info_of
                .iter()
                .map(|c| c.topic.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            index.lidar_frame,
            index
                .infos
                .iter()
                .map(|i| i.header.frame_id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        d.match_frames(opts.max_gap_s);
        Ok(d)
    }

    fn chunk(&self, i: usize) -> &ChunkIndex {
        &self.summary.chunk_indexes[i]
    }

    /// One pass over the chunks: the lidar and image messages' places and stamps, the first
    /// CameraInfo of each camera, every static transform.
    fn index(
        &self,
        lidar: &Channel,
        images: &[Arc<Channel>],
        infos: &[Arc<Channel>],
        tfs: &[Arc<Channel>],
    ) -> Result<Index, DriveError> {
        let bag = &self.bag;
        let mut out = Index {
            lidar: Vec::new(),
            images: vec![Vec::new(); images.len()],
            infos: Vec::new(),
            lidar_frame: String::new(),
            tf: Vec::new(),
        };
        let mut info_msgs: Vec<Option<msgs::CameraInfo>> = vec![None; infos.len()];
        let bad = |topic: &str, e: cdr::CdrError| {
            DriveError::invalid(bag, format!("a message of `{topic}`: {e}"))
        };
        for (ci, chunk) in self.summary.chunk_indexes.iter().enumerate() {
            let idx = self
                .summary
                .read_message_indexes(&self.map, chunk)
                .map_err(|e| mcap_err(bag, e))?;
            let is_stamped = |id: u16| id == lidar.id || images.iter().any(|c| c.id == id);
            let info_of = |id: u16| infos.iter().position(|c| c.id == id);
            // The messages this chunk must give, in offset order: every scan and image (its
            // header), the CameraInfos not yet read, every static transform (whole).
            let mut want: Vec<(MessageIndexEntry, Arc<Channel>)> = idx
                .into_iter()
                .filter(|(c, _)| {
                    is_stamped(c.id)
                        || info_of(c.id).is_some_and(|k| info_msgs[k].is_none())
                        || tfs.iter().any(|t| t.id == c.id)
                })
                .flat_map(|(c, v)| v.into_iter().map(move |e| (e, c.clone())))
                .collect();
            if want.is_empty() {
                continue;
            }
            want.sort_by_key(|(e, _)| e.offset);
            let in_chunk = |w: String| DriveError::invalid(bag, format!("chunk {ci}: {w}"));
            let mut cur = chunk::Cursor::open(&self.map, chunk).map_err(in_chunk)?;
            for (entry, ch) in want {
                let (id, topic) = (ch.id, &ch.topic);
                let max = if is_stamped(id) {
                    HEADER_BYTES
                } else {
                    u64::MAX
                };
                let m = cur.message(entry.offset, max).map_err(in_chunk)?;
                if m.channel != id {
                    return Err(in_chunk(format!(
                        "the index puts a message of `{topic}` at offset {}, the record there is of channel {}",
                        entry.offset, m.channel
                    )));
                }
                if is_stamped(id) {
                    let h = match msgs::read_header(&m.data) {
                        Ok(h) => h,
                        // A header longer than the prefix read: read the whole message.
                        Err(_) if m.len > m.data.len() as u64 => {
                            let whole = read_message(&self.map, chunk, &entry, id, false)
                                .map_err(in_chunk)?;
                            msgs::read_header(&whole).map_err(|e| bad(topic, e))?
                        }
                        Err(e) => return Err(bad(topic, e)),
                    };
                    let r = MsgRef {
                        chunk: ci,
                        channel: id,
                        whole: m.len.saturating_mul(2) >= chunk.uncompressed_size,
                        entry,
                        stamp_ns: h.stamp_ns,
                    };
                    if id == lidar.id {
                        if out.lidar_frame.is_empty() {
                            out.lidar_frame = h.frame_id;
                        }
                        out.lidar.push(r);
                    } else if let Some(k) = images.iter().position(|c| c.id == id) {
                        out.images[k].push(r);
                    }
                } else if let Some(k) = info_of(id) {
                    if info_msgs[k].is_none() {
                        info_msgs[k] =
                            Some(msgs::read_camera_info(&m.data).map_err(|e| bad(topic, e))?);
                    }
                } else {
                    out.tf
                        .extend(msgs::read_tf(&m.data).map_err(|e| bad(topic, e))?);
                }
            }
        }
        for (k, i) in info_msgs.into_iter().enumerate() {
            out.infos.push(i.ok_or_else(|| {
                DriveError::layout(
                    bag,
                    format!("CameraInfo topic `{}` has no messages", infos[k].topic),
                )
            })?);
        }
        out.lidar.sort_by_key(|r| r.stamp_ns);
        for v in &mut out.images {
            v.sort_by_key(|r| r.stamp_ns);
        }
        Ok(out)
    }

    fn build_rig(
        &self,
        lidar_frame: &str,
        infos: &[msgs::CameraInfo],
        tf: &[msgs::Transform],
    ) -> Result<calib::Rig, DriveError> {
        let tree = TfTree::new(tf);
        let mut rig = calib::Rig::default();
        for (cam, info) in self.cams.iter().zip(infos) {
            let t = tree
                .lidar_to(lidar_frame, &info.header.frame_id)
                .map_err(|what| DriveError::invalid(&self.bag, what))?;
            let k = nalgebra::Matrix3::from_row_slice(&info.k);
            let path = self.bag.join(&cam.topic);
            calib::geometry::check_intrinsics(&path, "CameraInfo.k", &k)?;
            rig.cameras.push(calib::Camera {
                name: cam.name.clone(),
                width: info.width,
                height: info.height,
                k,
                distortion: distortion(info)
                    .map_err(|w| DriveError::invalid(&self.bag, format!("`{}`: {w}", cam.topic)))?,
                rect: None,
                t_cam_lidar: t,
            });
        }
        Ok(rig)
    }

    fn match_frames(&mut self, max_gap_s: f64) {
        let gap = (max_gap_s * 1e9) as i128;
        for (i, l) in self.lidar.iter().enumerate() {
            let mut images = Vec::new();
            let mut matched = Vec::new();
            for cam in &self.cams {
                let j = nearest(&cam.msgs, l.stamp_ns)
                    .filter(|&j| (cam.msgs[j].stamp_ns as i128 - l.stamp_ns as i128).abs() <= gap);
                if let Some(j) = j {
                    images.push((
                        cam.name.clone(),
                        Source::Message {
                            bag: self.bag.clone(),
                            topic: cam.topic.clone(),
                            stamp_ns: cam.msgs[j].stamp_ns,
                        },
                    ));
                }
                matched.push(j);
            }
            self.frames.push(Frame {
                name: format!("{i:06}"),
                scan: Source::Message {
                    bag: self.bag.clone(),
                    topic: self.lidar_topic.clone(),
                    stamp_ns: l.stamp_ns,
                },
                timestamp_s: Some(l.stamp_ns as f64 * 1e-9),
                images,
            });
            self.matched.push(matched);
        }
    }

    fn message(&self, r: &MsgRef) -> Result<Vec<u8>, DriveError> {
        read_message(&self.map, self.chunk(r.chunk), &r.entry, r.channel, r.whole)
            .map_err(|w| DriveError::invalid(&self.bag, format!("chunk {}: {w}", r.chunk)))
    }
}

/// The whole payload of the message `entry` of channel `channel` in the chunk `index`, read
/// by decompressing the chunk in one call when it fills the chunk (`whole`), else streamed.
fn read_message(
    map: &[u8],
    index: &ChunkIndex,
    entry: &MessageIndexEntry,
    channel: u16,
    whole: bool,
) -> Result<Vec<u8>, String> {
    let m = if whole {
        chunk::whole(map, index, entry.offset)?
    } else {
        chunk::Cursor::open(map, index)?.message(entry.offset, u64::MAX)?
    };
    if m.channel != channel {
        return Err(format!(
            "the record at offset {} is of channel {}, not {channel}",
            entry.offset, m.channel
        ));
    }
    Ok(m.data)
}

struct Index {
    lidar: Vec<MsgRef>,
    images: Vec<Vec<MsgRef>>,
    infos: Vec<msgs::CameraInfo>,
    lidar_frame: String,
    tf: Vec<msgs::Transform>,
}

fn topics(c: &[Arc<Channel>]) -> String {
    if c.is_empty() {
        return "none".into();
    }
    c.iter()
        .map(|c| c.topic.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Index of the message whose stamp is nearest `t` (`msgs` sorted by stamp).
fn nearest(msgs: &[MsgRef], t: u64) -> Option<usize> {
    let i = msgs.partition_point(|m| m.stamp_ns < t);
    let cands = [i.checked_sub(1), (i < msgs.len()).then_some(i)];
    cands
        .into_iter()
        .flatten()
        .min_by_key(|&j| msgs[j].stamp_ns.abs_diff(t))
}

/// The distortion of a CameraInfo: `plumb_bob` (or `rational_polynomial` whose last three
/// terms are 0) as k1 k2 p1 p2 k3; `None` when every coefficient is 0.
fn distortion(info: &msgs::CameraInfo) -> Result<Option<calib::Distortion>, String> {
    let d = &info.d;
    if d.iter().all(|v| *v == 0.0) {
        return Ok(None);
    }
    let ok = match info.distortion_model.as_str() {
        "plumb_bob" => d.len() == 5 || d.len() == 4,
        "rational_polynomial" => d.len() >= 5 && d[5..].iter().all(|v| *v == 0.0),
        _ => false,
    };
    if !ok {
        return Err(format!(
            "distortion model `{}` with {} coefficients is not supported (plumb_bob is)",
            info.distortion_model,
            d.len()
        ));
    }
    Ok(Some(calib::Distortion {
        k1: d[0],
        k2: d[1],
        p1: d[2],
        p2: d[3],
        k3: d.get(4).copied().unwrap_or(0.0),
    }))
}

/// Static transforms as a tree: child -> (parent, child-to-parent).
struct TfTree {
    up: HashMap<String, (String, Matrix4<f64>)>,
}

impl TfTree {
    fn new(tf: &[msgs::Transform]) -> Self {
        let strip = |s: &str| s.trim_start_matches('/').to_string();
        TfTree {
            up: tf
                .iter()
                .map(|t| (strip(&t.child), (strip(&t.parent), t.matrix())))
                .collect(),
        }
    }

    /// `frame` to the root of its tree, and the root.
    fn to_root(&self, frame: &str) -> (String, Matrix4<f64>) {
        let mut f = frame.trim_start_matches('/').to_string();
        let mut m = Matrix4::identity();
        for _ in 0..64 {
            match self.up.get(&f) {
                Some((p, t)) => {
                    m = t * m;
                    f = p.clone();
                }
                None => break,
            }
        }
        (f, m)
    }

    /// Lidar frame to camera frame.
    fn lidar_to(&self, lidar: &str, cam: &str) -> Result<Matrix4<f64>, String> {
        let (rl, ml) = self.to_root(lidar);
        let (rc, mc) = self.to_root(cam);
        if rl != rc {
            return Err(format!("tf_static holds no chain between the lidar frame `{lidar}` and the camera frame `{cam}` (their roots: `{rl}`, `{rc}`)"));
        }
        let inv = mc
            .try_inverse()
            .ok_or_else(|| format!("the transform of `{cam}` is not invertible"))?;
        Ok(inv * ml)
    }
}

impl Drive for McapDrive {
    fn layout(&self) -> Layout {
        Layout::Mcap
    }
    fn images_by_stamp(&self) -> bool {
        true
    }
    fn root(&self) -> &Path {
        &self.bag
    }
    fn frames(&self) -> &[Frame] {
        &self.frames
    }
    fn cameras(&self) -> Vec<String> {
        self.cams.iter().map(|c| c.name.clone()).collect()
    }
    fn calibration(&self) -> String {
        self.calib_desc.clone()
    }
    fn calib_path(&self, _: usize) -> PathBuf {
        self.bag.clone()
    }
    fn rig(&self, i: usize) -> Result<calib::Rig, DriveError> {
        crate::frame_at(self, i)?;
        Ok(self.rig.clone())
    }
    fn read_scan(&self, i: usize) -> Result<autolabel::PointCloud, DriveError> {
        crate::frame_at(self, i)?;
        let data = self.message(&self.lidar[i])?;
        msgs::read_pointcloud2(&data).map(|(_, c)| c).map_err(|e| {
            DriveError::invalid(&self.bag, format!("`{}` frame {i}: {e}", self.lidar_topic))
        })
    }
    fn image(&self, i: usize, camera: &str) -> Result<ImageData, DriveError> {
        let f = crate::frame_at(self, i)?;
        let no = || DriveError::NoSuch {
            frame: f.name.clone(),
            what: format!("no image of camera `{camera}` within the stamp tolerance"),
        };
        let k = self
            .cams
            .iter()
            .position(|c| c.name == camera)
            .ok_or_else(no)?;
        let j = self.matched[i][k].ok_or_else(no)?;
        let cam = &self.cams[k];
        let data = self.message(&cam.msgs[j])?;
        let bad = |e: cdr::CdrError| {
            DriveError::invalid(
                &self.bag,
                format!("`{}` at {} ns: {e}", cam.topic, cam.msgs[j].stamp_ns),
            )
        };
        if cam.compressed {
            let (_, _, bytes) = msgs::read_compressed(&data).map_err(bad)?;
            let img = image::load_from_memory(bytes).map_err(|source| DriveError::Image {
                path: self.bag.clone(),
                source,
            })?;
            Ok(ImageData::Pixels(img.to_rgb8()))
        } else {
            Ok(ImageData::Pixels(msgs::read_image(&data).map_err(bad)?.1))
        }
    }
}
