//! Raw-byte DDS readers for the recorder: samples are kept exactly as they
//! arrived on the wire (CDR payload with its encapsulation header), never
//! decoded and re-encoded.

use ros2_client::QosProfile;
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SimpleDataReader};
use rustdds::{QosPolicies, RepresentationIdentifier, TopicKind};
use toddler_kit::{Kit, KitError};

/// Decodes nothing: prepends the encapsulation header to the payload bytes.
pub struct RawAdapter;

#[derive(Clone)]
pub struct RawDecoder;

impl<'de> Decode<'de, Vec<u8>> for RawDecoder {
    type Error = std::io::Error;
    fn decode_bytes(self, input: &'de [u8], encoding: RepresentationIdentifier) -> Result<Vec<u8>, Self::Error> {
        let mut out = Vec::with_capacity(input.len() + 4);
        out.extend_from_slice(&encoding.to_bytes());
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(input);
        Ok(out)
    }
}

impl DeserializerAdapter<Vec<u8>> for RawAdapter {
    type Error = std::io::Error;
    type Decoded = Vec<u8>;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[RepresentationIdentifier::CDR_LE]
    }
    fn transform_decoded(decoded: Vec<u8>) -> Vec<u8> {
        decoded
    }
}

impl DefaultDecoder<Vec<u8>> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

pub type RawReader = SimpleDataReader<Vec<u8>, RawAdapter>;

/// A raw reader on the relative topic `name` of ROS type `type_name`
/// (`pkg/msg/Type`), with the same QoS the publisher offers. It is listed
/// under the node in `ros_discovery_info` (`ros2 node info`, `ros2 topic
/// info -v`), as rosbag2's recorder's subscriptions are.
pub fn raw_reader(kit: &mut Kit, name: &str, type_name: &str, qos: &QosProfile) -> Result<RawReader, KitError> {
    let dds_err = |e: &dyn std::fmt::Display| KitError::Dds(format!("recorder reader {name}: {e}"));
    let (pkg, ty) = type_name
        .split_once("/msg/")
        .ok_or_else(|| KitError::Other(format!("{type_name} is not pkg/msg/Type")))?;
    let dds_type = format!("{pkg}::msg::dds_::{ty}_");
    let topic_name = format!("rt{}", kit.names().resolve(name)?);
    let policies: QosPolicies = qos.into();
    let participant = kit.context().domain_participant();
    let topic = participant
        .create_topic(topic_name, dds_type, &policies, TopicKind::NoKey)
        .map_err(|e| dds_err(&e))?;
    let subscriber = participant.create_subscriber(&policies).map_err(|e| dds_err(&e))?;
    let reader = subscriber
        .create_simple_datareader_no_key::<Vec<u8>, RawAdapter>(&topic, Some(policies))
        .map_err(|e| dds_err(&e))?;
    kit.node_mut().add_reader(reader.guid().into());
    Ok(reader)
}
