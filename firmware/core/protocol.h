/*
 * The framed serial protocol between a maglev DAQ and its host (docs/hardware.md), device side.
 *
 * Every frame, little-endian:
 *
 *     0xA5 0x5A | type u8 | seq u16 | length u8 | payload (length bytes) | crc u16
 *
 * seq counts the sender's frames modulo 2^16; crc is CRC-16/CCITT-FALSE (polynomial 0x1021,
 * initial value 0xFFFF, no reflection, no final XOR) over type, seq, length and payload.
 * The host's implementation is maglev_hardware.protocol; both are held to each other by
 * test/test_firmware_protocol.py.  No heap, no global state: every function works on the
 * caller's storage.
 */
#ifndef MAGLEV_DAQ_PROTOCOL_H
#define MAGLEV_DAQ_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define MLV_SYNC_0 0xA5u
#define MLV_SYNC_1 0x5Au
#define MLV_VERSION 1u
#define MLV_HEADER_BYTES 6u          /* sync word, type, seq, length */
#define MLV_MAX_PAYLOAD 255u
#define MLV_MAX_FRAME (MLV_HEADER_BYTES + MLV_MAX_PAYLOAD + 2u)
#define MLV_INFO_BYTES 17u
#define MLV_DECODER_CAPACITY 512u    /* > the longest frame a header can announce (262 bytes) */

enum mlv_frame_type {
    MLV_HELLO = 1,     /* host -> device, no payload: asks for INFO */
    MLV_INFO = 2,      /* device -> host: what the device is (mlv_info) */
    MLV_START = 3,     /* host -> device, no payload: stream from tick 0 */
    MLV_STOP = 4,      /* host -> device, no payload: stop streaming, outputs off */
    MLV_SAMPLES = 5,   /* device -> host: tick u32, one i16 A/D code per channel */
    MLV_COMMAND = 6    /* host -> device: tick u32 answered, one u16 D/A code per coil */
};

/* One decoded frame. */
typedef struct {
    uint8_t kind;
    uint16_t seq;
    uint8_t length;
    uint8_t payload[MLV_MAX_PAYLOAD];
} mlv_frame;

/* What a device says about itself in INFO: converter ranges in mV, the rate in mHz. */
typedef struct {
    uint8_t version;
    uint8_t channels;
    uint8_t coils;
    uint8_t adc_bits;
    uint8_t dac_bits;
    uint32_t rate_mhz;
    int16_t adc_low_mv, adc_high_mv;
    int16_t dac_low_mv, dac_high_mv;
} mlv_info;

/* What the decoder had to do to the byte stream (the host's LinkStatistics). */
typedef struct {
    uint32_t frames;
    uint32_t crc_errors;       /* impossible headers and failed CRCs: never acted on */
    uint32_t skipped_bytes;    /* bytes that did not start a frame */
    uint32_t lost_frames;      /* forward jumps of the sender's seq */
} mlv_link_stats;

/* Bytes in, frames out, resynchronising on the sync word after any damage. */
typedef struct {
    uint8_t buffer[MLV_DECODER_CAPACITY];
    size_t length;
    int have_seq;
    uint16_t next_seq;
    mlv_link_stats stats;
} mlv_decoder;

uint16_t mlv_crc16(const uint8_t *data, size_t n);

/* Writes the frame (type kind, sequence number seq, n payload bytes) into out, which holds
 * MLV_MAX_FRAME bytes; returns its length, 0 if n > MLV_MAX_PAYLOAD. */
size_t mlv_encode(uint8_t kind, uint16_t seq, const uint8_t *payload, size_t n, uint8_t *out);

/* INFO payload of info into out (MLV_INFO_BYTES); returns MLV_INFO_BYTES. */
size_t mlv_info_payload(const mlv_info *info, uint8_t *out);

/* SAMPLES payload (tick, n codes) into out (4 + 2 n bytes); returns its length, 0 if too long. */
size_t mlv_samples_payload(uint32_t tick, const int16_t *codes, size_t n, uint8_t *out);

/* COMMAND payload (tick, n codes) into out; returns its length, 0 if too long. */
size_t mlv_command_payload(uint32_t tick, const uint16_t *codes, size_t n, uint8_t *out);

/* The tick and the codes of a COMMAND payload of coils codes: 0, or -1 if its length is not
 * 4 + 2 coils. */
int mlv_parse_command(const uint8_t *payload, size_t length, size_t coils, uint32_t *tick, uint16_t *codes);

/* 1 if a frame of type kind can have a payload of length bytes, else 0. */
int mlv_possible_length(uint8_t kind, size_t length);

void mlv_decoder_init(mlv_decoder *decoder);

/* Adds received bytes, as many as fit (all of them when mlv_decoder_next has returned 0 since the
 * last write and n <= 250); returns how many it took. */
size_t mlv_decoder_write(mlv_decoder *decoder, const uint8_t *data, size_t n);

/* The next complete frame of the bytes written so far into out: 1, or 0 when more bytes are needed.
 * An impossible header or a failed CRC is counted as a CRC error and the search for the sync word
 * goes on from the byte after it; bytes that do not start a frame are skipped and counted. */
int mlv_decoder_next(mlv_decoder *decoder, mlv_frame *out);

#endif
