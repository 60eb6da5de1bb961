/* The framed serial protocol, device side (protocol.h). */
#include "protocol.h"

#include <string.h>

uint16_t mlv_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < n; ++i) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (int bit = 0; bit < 8; ++bit)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

static void put_u16(uint8_t *out, uint16_t value)
{
    out[0] = (uint8_t)(value & 0xFFu);
    out[1] = (uint8_t)(value >> 8);
}

static void put_u32(uint8_t *out, uint32_t value)
{
    for (int i = 0; i < 4; ++i)
        out[i] = (uint8_t)(value >> (8 * i));
}

static uint16_t get_u16(const uint8_t *in)
{
    return (uint16_t)(in[0] | (in[1] << 8));
}

static uint32_t get_u32(const uint8_t *in)
{
    return (uint32_t)in[0] | ((uint32_t)in[1] << 8) | ((uint32_t)in[2] << 16) | ((uint32_t)in[3] << 24);
}

size_t mlv_encode(uint8_t kind, uint16_t seq, const uint8_t *payload, size_t n, uint8_t *out)
{
    if (n > MLV_MAX_PAYLOAD)
        return 0;
    out[0] = MLV_SYNC_0;
    out[1] = MLV_SYNC_1;
    out[2] = kind;
    put_u16(out + 3, seq);
    out[5] = (uint8_t)n;
    if (n)
        memcpy(out + MLV_HEADER_BYTES, payload, n);
    put_u16(out + MLV_HEADER_BYTES + n, mlv_crc16(out + 2, 4 + n));
    return MLV_HEADER_BYTES + n + 2;
}

size_t mlv_info_payload(const mlv_info *info, uint8_t *out)
{
    out[0] = info->version;
    out[1] = info->channels;
    out[2] = info->coils;
    out[3] = info->adc_bits;
    out[4] = info->dac_bits;
    put_u32(out + 5, info->rate_mhz);
    put_u16(out + 9, (uint16_t)info->adc_low_mv);
    put_u16(out + 11, (uint16_t)info->adc_high_mv);
    put_u16(out + 13, (uint16_t)info->dac_low_mv);
    put_u16(out + 15, (uint16_t)info->dac_high_mv);
    return MLV_INFO_BYTES;
}

size_t mlv_samples_payload(uint32_t tick, const int16_t *codes, size_t n, uint8_t *out)
{
    if (4 + 2 * n > MLV_MAX_PAYLOAD)
        return 0;
    put_u32(out, tick);
    for (size_t i = 0; i < n; ++i)
        put_u16(out + 4 + 2 * i, (uint16_t)codes[i]);
    return 4 + 2 * n;
}

size_t mlv_command_payload(uint32_t tick, const uint16_t *codes, size_t n, uint8_t *out)
{
    if (4 + 2 * n > MLV_MAX_PAYLOAD)
        return 0;
    put_u32(out, tick);
    for (size_t i = 0; i < n; ++i)
        put_u16(out + 4 + 2 * i, codes[i]);
    return 4 + 2 * n;
}

int mlv_parse_command(const uint8_t *payload, size_t length, size_t coils, uint32_t *tick, uint16_t *codes)
{
    if (length != 4 + 2 * coils)
        return -1;
    *tick = get_u32(payload);
    for (size_t i = 0; i < coils; ++i)
        codes[i] = get_u16(payload + 4 + 2 * i);
    return 0;
}

int mlv_possible_length(uint8_t kind, size_t length)
{
    switch (kind) {
    case MLV_HELLO:
    case MLV_START:
    case MLV_STOP:
        return length == 0;
    case MLV_INFO:
        return length == MLV_INFO_BYTES;
    case MLV_SAMPLES:
    case MLV_COMMAND:
        return length >= 4 && (length - 4) % 2 == 0;
    default:
        return 0;
    }
}

void mlv_decoder_init(mlv_decoder *decoder)
{
    memset(decoder, 0, sizeof *decoder);
}

size_t mlv_decoder_write(mlv_decoder *decoder, const uint8_t *data, size_t n)
{
    size_t room = MLV_DECODER_CAPACITY - decoder->length;
    if (n > room)
        n = room;
    memcpy(decoder->buffer + decoder->length, data, n);
    decoder->length += n;
    return n;
}

/* Drops the first n buffered bytes. */
static void drop(mlv_decoder *decoder, size_t n)
{
    memmove(decoder->buffer, decoder->buffer + n, decoder->length - n);
    decoder->length -= n;
}

int mlv_decoder_next(mlv_decoder *decoder, mlv_frame *out)
{
    uint8_t *buffer = decoder->buffer;
    for (;;) {
        size_t start = 0;
        while (start + 1 < decoder->length && !(buffer[start] == MLV_SYNC_0 && buffer[start + 1] == MLV_SYNC_1))
            ++start;
        if (start + 1 >= decoder->length) {      /* no sync word: keep a last byte that may begin one */
            size_t keep = decoder->length && buffer[decoder->length - 1] == MLV_SYNC_0;
            decoder->stats.skipped_bytes += (uint32_t)(decoder->length - keep);
            drop(decoder, decoder->length - keep);
            return 0;
        }
        if (start) {
            decoder->stats.skipped_bytes += (uint32_t)start;
            drop(decoder, start);
        }
        if (decoder->length < MLV_HEADER_BYTES)
            return 0;
        uint8_t kind = buffer[2], length = buffer[5];
        uint16_t seq = get_u16(buffer + 3);
        if (!mlv_possible_length(kind, length)) {  /* not a frame header: look for the next sync word */
            ++decoder->stats.crc_errors;
            drop(decoder, 2);
            continue;
        }
        size_t end = MLV_HEADER_BYTES + length + 2;
        if (decoder->length < end)
            return 0;
        if (get_u16(buffer + end - 2) != mlv_crc16(buffer + 2, end - 4)) {
            ++decoder->stats.crc_errors;          /* not a frame after all */
            drop(decoder, 2);
            continue;
        }
        out->kind = kind;
        out->seq = seq;
        out->length = length;
        memcpy(out->payload, buffer + MLV_HEADER_BYTES, length);
        drop(decoder, end);
        if (decoder->have_seq) {
            uint16_t gap = (uint16_t)(seq - decoder->next_seq);
            if (gap > 0 && gap < 0x8000u)         /* a backwards jump: a repeat or a restarted sender */
                decoder->stats.lost_frames += gap;
        }
        decoder->have_seq = 1;
        decoder->next_seq = (uint16_t)(seq + 1);
        ++decoder->stats.frames;
        return 1;
    }
}
