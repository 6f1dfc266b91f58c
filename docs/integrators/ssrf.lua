-- Wireshark / tshark dissector for SSRF v2, the reduced point cloud seamstream sends to the robot
-- (docs/robot_link.md). Heuristic on UDP: any datagram starting with "SSRF" version 2.
--   tshark -X lua_script:docs/integrators/ssrf.lua -r capture.pcap -Y ssrf
-- It checks what the robot checks before it trusts a frame: the CRC-32C, and that the cell records
-- fill the payload exactly and add up to the header's cell and point counts. A bad frame is marked
-- (expert info, and ssrf.crc32c.good / ssrf.counts.good false): filter with -Y "ssrf.bad".
local ssrf = Proto("ssrf", "seamstream reduced frame")

local f = ssrf.fields
f.magic      = ProtoField.string("ssrf.magic", "Magic")
f.version    = ProtoField.uint8("ssrf.version", "Version")
f.flags      = ProtoField.uint8("ssrf.flags", "Flags", base.HEX)
f.auth       = ProtoField.bool("ssrf.authenticated", "Authenticated", 8, nil, 0x01)
f.key_check  = ProtoField.uint16("ssrf.key_check", "Key check", base.HEX)
f.scan_id    = ProtoField.uint32("ssrf.scan_id", "Scan id")
f.sequence   = ProtoField.uint32("ssrf.sequence", "Frame sequence (freshness, low 32 bits)")
f.timestamp  = ProtoField.uint64("ssrf.timestamp_ns", "Timestamp (ns)")
f.travel_min = ProtoField.int32("ssrf.travel_min_um", "Travel span start (um)")
f.travel_max = ProtoField.int32("ssrf.travel_max_um", "Travel span end (um)")
f.quantum    = ProtoField.uint32("ssrf.quantum_nm", "Quantum (nm)")
f.cells      = ProtoField.uint16("ssrf.cells", "Cells")
f.points     = ProtoField.uint16("ssrf.points", "Points")
f.cell       = ProtoField.bytes("ssrf.cell", "Cell record")
f.cell_class = ProtoField.uint8("ssrf.cell.class", "Class", base.DEC, {[0] = "flat", [1] = "steep"})
f.cell_count = ProtoField.uint32("ssrf.cell.points", "Points in cell")
f.mac        = ProtoField.bytes("ssrf.mac", "MAC (truncated)")
f.crc        = ProtoField.uint32("ssrf.crc32c", "CRC-32C", base.HEX)
f.crc_good   = ProtoField.bool("ssrf.crc32c.good", "CRC-32C good")
f.counts_good = ProtoField.bool("ssrf.counts.good", "Cell and point counts good")
f.bad        = ProtoField.bool("ssrf.bad", "Bad frame (the robot rejects it)")

local e_crc = ProtoExpert.new("ssrf.crc32c.bad", "CRC-32C does not match the frame", expert.group.CHECKSUM, expert.severity.ERROR)
local e_counts = ProtoExpert.new("ssrf.counts.bad", "Cell records disagree with the header's counts", expert.group.MALFORMED,
                                 expert.severity.ERROR)
ssrf.experts = {e_crc, e_counts}

-- CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), table-driven.
local crc_table = {}
for i = 0, 255 do
  local c = i
  for _ = 1, 8 do
    if bit32.band(c, 1) == 1 then c = bit32.bxor(bit32.rshift(c, 1), 0x82F63B78) else c = bit32.rshift(c, 1) end
  end
  crc_table[i] = c
end
local function crc32c(bytes, n)
  local c = 0xFFFFFFFF
  for i = 0, n - 1 do
    c = bit32.bxor(crc_table[bit32.band(bit32.bxor(c, bytes:get_index(i)), 0xFF)], bit32.rshift(c, 8))
  end
  return bit32.bxor(c, 0xFFFFFFFF)
end

local HEADER = 40

-- LEB128 varint at offset o of a TvbRange-backed ByteArray; returns value, next offset (nil on overrun).
local function varint(bytes, o, limit)
  local v, shift = 0, 0
  while o < limit do
    local b = bytes:get_index(o)
    v = v + (b % 128) * (2 ^ shift)
    o = o + 1
    if b < 128 then return v, o end
    shift = shift + 7
    if shift > 63 then return nil end
  end
  return nil
end

local function dissect(tvb, pinfo, tree)
  local len = tvb:len()
  if len < HEADER + 4 then return 0 end
  if tvb(0, 4):string() ~= "SSRF" or tvb(4, 1):uint() ~= 2 then return 0 end
  pinfo.cols.protocol = "SSRF"
  local t = tree:add(ssrf, tvb(), "seamstream reduced frame")
  t:add(f.magic, tvb(0, 4))
  t:add(f.version, tvb(4, 1))
  local flags = tvb(5, 1):uint()
  t:add(f.flags, tvb(5, 1))
  t:add(f.auth, tvb(5, 1))
  t:add_le(f.key_check, tvb(6, 2))
  t:add_le(f.scan_id, tvb(8, 4))
  t:add_le(f.sequence, tvb(12, 4))
  t:add_le(f.timestamp, tvb(16, 8))
  t:add_le(f.travel_min, tvb(24, 4))
  t:add_le(f.travel_max, tvb(28, 4))
  t:add_le(f.quantum, tvb(32, 4))
  t:add_le(f.cells, tvb(36, 2))
  t:add_le(f.points, tvb(38, 2))
  local trailer = 4 + ((flags % 2 == 1) and 8 or 0)
  local payload_end = len - trailer
  -- Cell records: three zigzag origin deltas, (count << 1 | class), then count x 3 offsets.
  local bytes = tvb(0, len):bytes()
  local o = HEADER
  local cells, points, complete = 0, 0, true
  while o < payload_end do
    local start = o
    local ok = true
    for _ = 1, 3 do
      local _, n = varint(bytes, o, payload_end)
      if not n then ok = false break end
      o = n
    end
    if not ok then complete = false break end
    local cc, n = varint(bytes, o, payload_end)
    if not n then complete = false break end
    o = n
    local count, class = math.floor(cc / 2), cc % 2
    for _ = 1, count * 3 do
      local _, m = varint(bytes, o, payload_end)
      if not m then ok = false break end
      o = m
    end
    if not ok then complete = false break end
    local ct = t:add(f.cell, tvb(start, o - start))
    ct:add(f.cell_class, class)
    ct:add(f.cell_count, count)
    cells = cells + 1
    points = points + count
  end
  if flags % 2 == 1 then t:add(f.mac, tvb(payload_end, 8)) end
  local crc_item = t:add_le(f.crc, tvb(len - 4, 4))
  local crc_ok = crc32c(bytes, len - 4) == tvb(len - 4, 4):le_uint()
  local counts_ok = complete and o == payload_end and cells == tvb(36, 2):le_uint() and points == tvb(38, 2):le_uint()
  t:add(f.crc_good, crc_ok)
  t:add(f.counts_good, counts_ok)
  t:add(f.bad, not (crc_ok and counts_ok))
  if not crc_ok then crc_item:add_proto_expert_info(e_crc) end
  if not counts_ok then
    t:add_proto_expert_info(e_counts, string.format("Cell records: %d cells, %d points; header: %d cells, %d points", cells, points,
                                                    tvb(36, 2):le_uint(), tvb(38, 2):le_uint()))
  end
  pinfo.cols.info = string.format("SSRF seq %u, %u cells, %u points%s%s", tvb(12, 4):le_uint(), tvb(36, 2):le_uint(),
                                  tvb(38, 2):le_uint(), (flags % 2 == 1) and ", authenticated" or "",
                                  (crc_ok and counts_ok) and "" or " [BAD]")
  return len
end

function ssrf.dissector(tvb, pinfo, tree) return dissect(tvb, pinfo, tree) end

ssrf:register_heuristic("udp", function(tvb, pinfo, tree) return dissect(tvb, pinfo, tree) > 0 end)
