//! Shared by the log's tests: a protobuf wire reader of our own (independent of the SDK's
//! encoder) and a short closed-loop run.

/// One decoded protobuf field value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value<'a> {
    /// Wire type 0.
    Varint(u64),
    /// Wire type 1.
    Fixed64(u64),
    /// Wire type 2 (strings, bytes, nested messages, packed arrays).
    Bytes(&'a [u8]),
    /// Wire type 5.
    Fixed32(u32),
}

fn varint(buf: &[u8], at: &mut usize) -> u64 {
    let mut v = 0u64;
    let mut shift = 0;
    loop {
        let b = buf[*at];
        *at += 1;
        v |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return v;
        }
        shift += 7;
    }
}

/// The fields of a protobuf message as (field number, value), in wire order.
pub fn fields(buf: &[u8]) -> Vec<(u32, Value<'_>)> {
    let mut at = 0;
    let mut out = Vec::new();
    while at < buf.len() {
        let key = varint(buf, &mut at);
        let field = (key >> 3) as u32;
        let value = match key & 7 {
            0 => Value::Varint(varint(buf, &mut at)),
            1 => {
                let v = u64::from_le_bytes(buf[at..at + 8].try_into().unwrap());
                at += 8;
                Value::Fixed64(v)
            }
            2 => {
                let n = varint(buf, &mut at) as usize;
                let v = &buf[at..at + n];
                at += n;
                Value::Bytes(v)
            }
            5 => {
                let v = u32::from_le_bytes(buf[at..at + 4].try_into().unwrap());
                at += 4;
                Value::Fixed32(v)
            }
            w => panic!("wire type {w}"),
        };
        out.push((field, value));
    }
    out
}

/// The floats of field `field` (packed or one by one).
#[allow(dead_code)] // not every test reads floats
pub fn floats(buf: &[u8], field: u32) -> Vec<f32> {
    let mut out = Vec::new();
    for (f, v) in fields(buf) {
        if f != field {
            continue;
        }
        match v {
            Value::Bytes(b) => out.extend(
                b.chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap())),
            ),
            Value::Fixed32(x) => out.push(f32::from_bits(x)),
            other => panic!("field {field}: {other:?}"),
        }
    }
    out
}

/// The first value of field `field`.
pub fn field(buf: &[u8], field: u32) -> Option<Value<'_>> {
    fields(buf)
        .into_iter()
        .find(|(f, _)| *f == field)
        .map(|(_, v)| v)
}
