#!/usr/bin/env node
// Validates toddler episode bags with the TypeScript decoders Foxglove itself
// uses for ROS 2: npm @mcap/core (+ @mcap/nodejs, @mcap/support for zstd),
// @foxglove/rosmsg and @foxglove/rosmsg2-serialization.
//
// For every bag:
// - McapStreamReader over the whole file with CRC validation: every record
//   parses, chunk CRCs hold, the file ends with a Footer and magic (a
//   truncated file fails here);
// - McapIndexedReader through the summary: profile `ros2`, Statistics
//   present, every chunk index within the messages' time range (no empty
//   first chunk: Lichtblick/Foxglove would start the timeline in 1970),
//   message counts equal to the stream pass and the Statistics;
// - every schema parsed with parse(text, {ros2: true}); every message read
//   with MessageReader.readMessage, and **no trailing bytes**
//   (lastReadHadTrailingBytes, i.e. payload and schema text agree in length);
// - log-time order, log_time == publish_time, every header.stamp == log_time;
// - optional: --expect per-topic counts and --sidecar field-by-field equality
//   (uint64/int64 arrive as BigInt; the sidecar is parsed keeping big integers).
//
// usage: node validate.mjs BAG_OR_DIR... [--sidecar FILE_OR_DIR] [--expect /t=N,...] [--expect-subset]

import { readFileSync, readdirSync, statSync, existsSync } from "node:fs";
import { open } from "node:fs/promises";
import { join, basename } from "node:path";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const NAME = "validate.mjs (@mcap/core + @foxglove/rosmsg + @foxglove/rosmsg2-serialization)";

class Failure extends Error {}

function parseArgs(argv) {
  const args = { bags: [], sidecar: undefined, expect: undefined, expectSubset: false };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === "--sidecar") args.sidecar = argv[++i];
    else if (a === "--expect") args.expect = argv[++i];
    else if (a === "--expect-subset") args.expectSubset = true;
    else if (a === "-h" || a === "--help") {
      console.log("usage: node validate.mjs BAG_OR_DIR... [--sidecar FILE_OR_DIR] [--expect /t=N,...] [--expect-subset]");
      process.exit(0);
    } else if (a.startsWith("--")) throw new Error(`unknown option ${a}`);
    else args.bags.push(a);
  }
  if (args.bags.length === 0) throw new Error("no bag given");
  return args;
}

function findBags(paths) {
  const out = [];
  const walk = (dir) => {
    for (const e of readdirSync(dir, { withFileTypes: true }).sort((a, b) => (a.name < b.name ? -1 : 1))) {
      const p = join(dir, e.name);
      if (e.isDirectory()) walk(p);
      else if (e.name.endsWith(".mcap")) out.push(p);
      else if (e.name.endsWith(".mcap.part")) console.error(`note: ${p}: unfinished bag (.part), not validated`);
    }
  };
  for (const p of paths) {
    if (!existsSync(p)) throw new Error(`${p}: no such file or directory`);
    if (statSync(p).isDirectory()) {
      const before = out.length;
      walk(p);
      if (out.length === before) throw new Error(`${p}: no *.mcap files in this directory`);
    } else out.push(p);
  }
  return out;
}

function parseExpect(text) {
  if (!text) return undefined;
  const out = new Map();
  for (const item of text.split(",").map((s) => s.trim()).filter(Boolean)) {
    const k = item.lastIndexOf("=");
    const n = item.slice(k + 1);
    if (k <= 0 || !/^\d+$/.test(n)) throw new Error(`bad --expect item ${item}`);
    out.set(item.slice(0, k), Number(n));
  }
  return out;
}

// JSON.parse that keeps integers beyond 2^53 exact (as BigInt): u64 seeds and
// counters must survive the comparison.
const BIG = "\u0000bigint:";
function parseJsonBig(text) {
  let out = "";
  let i = 0;
  while (i < text.length) {
    const c = text[i];
    if (c === '"') {
      let j = i + 1;
      while (text[j] !== '"') j += text[j] === "\\" ? 2 : 1;
      out += text.slice(i, j + 1);
      i = j + 1;
    } else if (c === "-" || (c >= "0" && c <= "9")) {
      let j = i + 1;
      while (j < text.length && /[0-9eE.+-]/.test(text[j])) j++;
      const tok = text.slice(i, j);
      out += /^-?\d+$/.test(tok) && !Number.isSafeInteger(Number(tok)) ? JSON.stringify(BIG + tok) : tok;
      i = j;
    } else {
      out += c;
      i++;
    }
  }
  return JSON.parse(out, (_k, v) => (typeof v === "string" && v.startsWith(BIG) ? BigInt(v.slice(BIG.length)) : v));
}

function loadSidecar(path) {
  const perTopic = new Map();
  readFileSync(path, "utf8")
    .split("\n")
    .forEach((line, n) => {
      if (!line.trim()) return;
      let rec;
      try {
        rec = parseJsonBig(line);
      } catch (e) {
        throw new Failure(`${path}:${n + 1}: bad JSON: ${e.message}`);
      }
      if (!perTopic.has(rec.topic)) perTopic.set(rec.topic, []);
      perTopic.get(rec.topic).push(rec);
    });
  for (const recs of perTopic.values()) recs.sort((a, b) => (BigInt(a.log_time) < BigInt(b.log_time) ? -1 : BigInt(a.log_time) > BigInt(b.log_time) ? 1 : 0));
  return perTopic;
}

function show(v) {
  return typeof v === "bigint" ? `${v}n` : JSON.stringify(v);
}

function compare(d, e, path) {
  if (e === null) {
    if (!(typeof d === "number" && !Number.isFinite(d))) throw new Failure(`${path}: decoded ${show(d)}, sidecar null (non-finite)`);
  } else if (Array.isArray(e)) {
    if (!(Array.isArray(d) || ArrayBuffer.isView(d))) throw new Failure(`${path}: decoded ${typeof d}, expected an array of ${e.length}`);
    if (d.length !== e.length) throw new Failure(`${path}: ${d.length} elements, sidecar has ${e.length}`);
    for (let i = 0; i < e.length; i++) compare(d[i], e[i], `${path}[${i}]`);
  } else if (typeof e === "object" && typeof e !== "bigint") {
    if (typeof d !== "object" || d === null || Array.isArray(d)) throw new Failure(`${path}: decoded ${show(d)}, expected a message`);
    const dk = Object.keys(d).sort();
    const ek = Object.keys(e).sort();
    if (dk.join() !== ek.join()) throw new Failure(`${path}: fields [${dk}] != sidecar fields [${ek}]`);
    for (const k of ek) compare(d[k], e[k], `${path}.${k}`);
  } else if (typeof e === "bigint" || typeof d === "bigint") {
    let eq;
    try {
      eq = BigInt(d) === BigInt(e);
    } catch {
      eq = false;
    }
    if (!eq) throw new Failure(`${path}: decoded ${show(d)}, sidecar ${show(e)}`);
  } else if (d !== e) {
    throw new Failure(`${path}: decoded ${show(d)}, sidecar ${show(e)}`);
  }
}

function* stamps(v, path = "") {
  if (v === null || typeof v !== "object" || ArrayBuffer.isView(v)) return;
  if (Array.isArray(v)) {
    for (let i = 0; i < v.length; i++) yield* stamps(v[i], `${path}[${i}]`);
    return;
  }
  for (const [k, x] of Object.entries(v)) {
    if (k === "header" && x && typeof x === "object" && x.stamp && "sec" in x.stamp) {
      yield [`${path}.header.stamp`, BigInt(x.stamp.sec) * 1_000_000_000n + BigInt(x.stamp.nanosec)];
    } else if (x && typeof x === "object") yield* stamps(x, `${path}.${k}`);
  }
}

async function validate(bag, args, nBags, decompressHandlers) {
  // 1. Whole file, sequentially, CRCs on.
  const bytes = readFileSync(bag);
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(bytes);
  let streamMessages = 0;
  let footer = false;
  try {
    for (let r; (r = stream.nextRecord()); ) {
      if (r.type === "Message") streamMessages++;
      if (r.type === "Footer") footer = true;
    }
  } catch (e) {
    throw new Failure(`stream read: ${e.message}`);
  }
  if (!stream.done() || !footer) throw new Failure(`stream read: file ends before the Footer and closing magic (${stream.bytesRemaining()} bytes unparsed)`);

  // 2. Through the summary, as Foxglove opens a local file.
  const handle = await open(bag, "r");
  try {
    let reader;
    try {
      reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    } catch (e) {
      throw new Failure(`indexed open: ${e.message}`);
    }
    if (reader.header.profile !== "ros2") throw new Failure(`header profile ${JSON.stringify(reader.header.profile)}, expected "ros2"`);
    const stats = reader.statistics;
    if (!stats) throw new Failure("no Statistics record");
    for (const [i, ci] of reader.chunkIndexes.entries()) {
      if (ci.messageStartTime < stats.messageStartTime || ci.messageEndTime > stats.messageEndTime) {
        throw new Failure(
          `chunk index ${i} spans ${ci.messageStartTime}..${ci.messageEndTime}, outside the messages' ${stats.messageStartTime}..${stats.messageEndTime}`,
        );
      }
      if (ci.compression !== "zstd") throw new Failure(`chunk index ${i}: compression ${ci.compression}`);
    }
    const readers = new Map();
    let definitions = 0;
    for (const [id, schema] of reader.schemasById) {
      if (schema.encoding !== "ros2msg") throw new Failure(`schema ${schema.name}: encoding ${schema.encoding}`);
      let defs;
      try {
        defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
      } catch (e) {
        throw new Failure(`schema ${schema.name}: @foxglove/rosmsg parse: ${e.message}`);
      }
      definitions += defs.length;
      readers.set(id, new MessageReader(defs));
    }
    const channels = new Map();
    for (const [id, ch] of reader.channelsById) {
      if (ch.messageEncoding !== "cdr") throw new Failure(`${ch.topic}: message encoding ${ch.messageEncoding}`);
      const r = readers.get(ch.schemaId);
      if (!r) throw new Failure(`${ch.topic}: schema ${ch.schemaId} missing`);
      channels.set(id, { topic: ch.topic, reader: r, schema: reader.schemasById.get(ch.schemaId).name });
    }

    const counts = new Map();
    const decoded = new Map();
    let prev = -1n;
    let total = 0;
    try {
      for await (const m of reader.readMessages({ validateCrcs: true })) {
        const ch = channels.get(m.channelId);
        const where = `${ch.topic} message at log_time ${m.logTime}`;
        if (m.logTime < prev) throw new Failure(`${where}: not in log-time order`);
        prev = m.logTime;
        if (m.logTime !== m.publishTime) throw new Failure(`${where}: publish_time ${m.publishTime} != log_time`);
        let msg;
        try {
          msg = ch.reader.readMessage(m.data);
        } catch (e) {
          throw new Failure(`${where}: readMessage(${ch.schema}): ${e.message}`);
        }
        if (ch.reader.lastReadHadTrailingBytes()) {
          throw new Failure(`${where}: ${m.data.byteLength - ch.reader.lastReadByteLength()} trailing bytes after ${ch.schema} (payload and schema disagree)`);
        }
        // Static transforms are timeless (stamp 0); each file carries a copy at its episode's start.
        if (!ch.topic.endsWith("/tf_static")) for (const [p, ns] of stamps(msg)) if (ns !== m.logTime) throw new Failure(`${where}: ${p} = ${ns} != log_time`);
        counts.set(ch.topic, (counts.get(ch.topic) ?? 0) + 1);
        if (!decoded.has(ch.topic)) decoded.set(ch.topic, []);
        decoded.get(ch.topic).push([m.logTime, msg]);
        total++;
      }
    } catch (e) {
      if (e instanceof Failure) throw e;
      throw new Failure(`readMessages: ${e.message}`);
    }
    if (BigInt(total) !== stats.messageCount || total !== streamMessages) {
      throw new Failure(`read ${total} messages through the index, ${streamMessages} in the stream, Statistics says ${stats.messageCount}`);
    }

    const expect = parseExpect(args.expect);
    if (expect) {
      const problems = [];
      for (const [t, n] of expect) if ((counts.get(t) ?? 0) !== n) problems.push(`${t}: ${counts.get(t) ?? 0} messages, expected ${n}`);
      if (!args.expectSubset) for (const [t, n] of counts) if (!expect.has(t)) problems.push(`${t}: ${n} messages on a topic not in --expect`);
      if (problems.length) throw new Failure(`per-topic counts: ${problems.join("; ")}`);
    }

    let compared = 0;
    let sidecarPath;
    if (args.sidecar) {
      if (existsSync(args.sidecar) && statSync(args.sidecar).isDirectory()) sidecarPath = join(args.sidecar, basename(bag).replace(/\.mcap$/, ".jsonl"));
      else if (nBags !== 1) throw new Failure("--sidecar FILE needs exactly one bag");
      else sidecarPath = args.sidecar;
      const side = loadSidecar(sidecarPath);
      const bt = [...decoded.keys()].sort().join();
      const st = [...side.keys()].sort().join();
      if (bt !== st) throw new Failure(`topics in bag [${bt}] != topics in sidecar [${st}]`);
      for (const [topic, recs] of side) {
        const got = decoded.get(topic);
        if (got.length !== recs.length) throw new Failure(`${topic}: ${got.length} messages in bag, ${recs.length} in sidecar`);
        recs.forEach((rec, i) => {
          if (got[i][0] !== BigInt(rec.log_time)) throw new Failure(`${topic}[${i}]: log_time ${got[i][0]}, sidecar ${rec.log_time}`);
          compare(got[i][1], rec.msg, `${topic}[${i}]`);
          compared++;
        });
      }
    }
    return (
      `${total} messages read on ${counts.size} topics, 0 with trailing bytes, ${reader.schemasById.size} schemas ` +
      `(${definitions} definitions), ${reader.chunkIndexes.length} zstd chunks, CRCs valid` +
      (sidecarPath ? `, ${compared}/${total} equal to the sidecar` : "")
    );
  } finally {
    await handle.close();
  }
}

async function main() {
  let args, bags;
  try {
    args = parseArgs(process.argv.slice(2));
    bags = findBags(args.bags);
  } catch (e) {
    console.error(`FAIL ${NAME}: ${e.message}`);
    process.exit(2);
  }
  const decompressHandlers = await loadDecompressHandlers();
  let failed = 0;
  const summaries = [];
  for (const bag of bags) {
    try {
      summaries.push(await validate(bag, args, bags.length, decompressHandlers));
    } catch (e) {
      failed++;
      console.error(`FAIL ${NAME} ${bag}: ${e instanceof Failure ? e.message : e.stack}`);
    }
  }
  if (failed) {
    console.error(`FAIL ${NAME}: ${failed} of ${bags.length} bags failed`);
    process.exit(1);
  }
  if (bags.length === 1) console.log(`OK ${NAME}: ${summaries[0]}`);
  else {
    bags.forEach((b, i) => console.log(`  ${basename(b)}: ${summaries[i]}`));
    console.log(`OK ${NAME}: ${bags.length} bags`);
  }
}

await main();
