/* quadhil-fw: the firmware as a POSIX program (software in the loop).
 *
 *   quadhil-fw --hil URL [--ground URL] [--design KEY=VALUE ...] [--geometry paper|px4_quad_x]
 *              [--estimator filter|truth] [--rate-hz N] [--link-timeout-s S] [--log PATH]
 *              [--counters PATH]
 *
 * Links as board_host.c says. --design sets the controller's design model (the mission's
 * [design] table: what a board has compiled in), e.g. --design inertia_kg_m2=3.9e-3,3.9e-3,7.2e-3.
 * --log writes the tick log PATH.bin (hil_bridge.ticklog's binary form: a JSON header line,
 * then one little-endian float64 record per tick with the columns of
 * controller.core.flight_core.VEHICLE_LOG_COLUMNS), flushed every 1000 ticks so a killed run
 * leaves its rows. SIGINT / SIGTERM end the loop; the counters are then printed as one JSON
 * line on stdout (and written to --counters PATH).
 */
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "board.h"
#include "fw_app.h"
#include "host_board.h"

#define LOG_FLUSH_ROWS 1000

static volatile sig_atomic_t stop;
static FILE *tick_log;
static unsigned long log_rows;

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static int parse_floats(const char *s, float *out, int n)
{
    for (int i = 0; i < n; i++) {
        char *end;
        out[i] = strtof(s, &end);
        if (end == s)
            return -1;
        s = end;
        if (i + 1 < n) {
            if (*s != ',')
                return -1;
            s++;
        }
    }
    return *s == '\0' ? 0 : -1;
}

static int set_design(design_params *d, const char *kv)
{
    static const struct {
        const char *key;
        size_t offset;
        int n;
    } keys[] = {
        {"mass_kg", offsetof(design_params, mass_kg), 1},
        {"inertia_kg_m2", offsetof(design_params, inertia_kg_m2), 3},
        {"thrust_coefficient_N_s2", offsetof(design_params, thrust_coefficient_N_s2), 1},
        {"moment_coefficient_m", offsetof(design_params, moment_coefficient_m), 1},
        {"motor_time_constant_s", offsetof(design_params, motor_time_constant_s), 1},
        {"esc_gain_rad_s", offsetof(design_params, esc_gain_rad_s), 1},
        {"esc_offset_rad_s", offsetof(design_params, esc_offset_rad_s), 1},
        {"rotor_speed_min_rad_s", offsetof(design_params, rotor_speed_min_rad_s), 1},
        {"rotor_speed_max_rad_s", offsetof(design_params, rotor_speed_max_rad_s), 1},
        {"arm_length_m", offsetof(design_params, arm_length_m), 1},
        {"gravity_m_s2", offsetof(design_params, gravity_m_s2), 1},
    };
    const char *eq = strchr(kv, '=');
    if (!eq)
        return -1;
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        if (strlen(keys[i].key) == (size_t)(eq - kv) && strncmp(kv, keys[i].key, (size_t)(eq - kv)) == 0)
            return parse_floats(eq + 1, (float *)(void *)((char *)d + keys[i].offset), keys[i].n);
    }
    return -1;
}

static int usage(const char *why)
{
    fprintf(stderr, "quadhil-fw: %s\nusage: quadhil-fw --hil URL [--ground URL] "
            "[--design KEY=VALUE ...] [--geometry paper|px4_quad_x] [--estimator filter|truth] "
            "[--rate-hz N] [--link-timeout-s S] [--log PATH] [--counters PATH]\n", why);
    return 2;
}

static void log_tick(const fc_core *core)
{
    double rec[2 + FC_LOG_N];
    int64_t t, mt;
    float v[FC_LOG_N];
    fc_log_row(core, &t, &mt, v);
    rec[0] = (double)t;
    rec[1] = (double)mt;
    for (int i = 0; i < FC_LOG_N; i++)
        rec[2 + i] = (double)v[i];
    fwrite(rec, sizeof rec, 1, tick_log);
    if (++log_rows % LOG_FLUSH_ROWS == 0)
        fflush(tick_log);
}

static int open_log(const char *path)
{
    char bin[4096];
    snprintf(bin, sizeof bin, "%s.bin", path);
    tick_log = fopen(bin, "wb");
    if (!tick_log) {
        perror(bin);
        return -1;
    }
    fputs("{\"format\": \"quadhil-ticklog-1\", \"columns\": [\"t_us\", \"mission_t_us\"", tick_log);
    for (int i = 0; i < FC_LOG_N; i++)
        fprintf(tick_log, ", \"%s\"", fc_log_column(i));
    fputs("]}\n", tick_log);
    fflush(tick_log);
    return 0;
}

static void print_counters(FILE *f)
{
    const fw_counters *c = fw_app_counters();
    const fc_counters *k = fc_get_counters(fw_app_core());
    static const char *const names[2] = {"hil", "ground"};
    fprintf(f, "{");
    for (int i = 0; i < 2; i++) {
        const fw_link_counters *l = &c->link[i];
        const host_link *h = host_board_link((board_link)i);
        fprintf(f, "\"%s\": {\"bytes_in\": %u, \"frames_in\": %u, \"bytes_out\": %u, "
                "\"frames_out\": %u, \"bytes_dropped\": %u, \"crc_errors\": %u, "
                "\"parse_errors\": %u, \"foreign_system\": %u, \"not_for_us\": %u, "
                "\"unknown\": %u, \"foreign_datagrams\": %llu}, ",
                names[i], l->bytes_in, l->frames_in, l->bytes_out, l->frames_out,
                l->bytes_dropped, l->crc_errors, l->parse_errors, l->foreign_system,
                l->not_for_us, l->unknown, (unsigned long long)h->foreign_datagrams);
    }
    fprintf(f, "\"sensor_frames\": %u, \"duplicate_sensor\": %u, \"stale_sensor\": %u, "
            "\"other_sensor_id\": %u, \"refused_ticks\": %u, \"gps_frames\": %u, "
            "\"truth_frames\": %u, \"links_lost\": %u, \"tick_us_max\": %u, "
            "\"tick_us_total\": %llu, ",
            c->sensor_frames, c->duplicate_sensor, c->stale_sensor, c->other_sensor_id,
            c->refused_ticks, c->gps_frames, c->truth_frames, c->links_lost, c->tick_us_max,
            (unsigned long long)c->tick_us_total);
    fprintf(f, "\"commands\": %u, \"commands_duplicate\": %u, \"commands_unsupported\": %u, "
            "\"commands_refused\": %u, \"params_sent\": %u, \"params_set\": %u, "
            "\"params_rejected\": %u, \"params_unknown\": %u, \"mission_uploads\": %u, "
            "\"mission_items_in\": %u, \"mission_rejected\": %u, \"mission_duplicates\": %u, "
            "\"statustexts\": %u, ",
            c->commands, c->commands_duplicate, c->commands_unsupported, c->commands_refused,
            c->params_sent, c->params_set, c->params_rejected, c->params_unknown,
            c->mission_uploads, c->mission_items_in, c->mission_rejected,
            c->mission_duplicates, c->statustexts);
    fprintf(f, "\"core\": {\"ticks\": %u, \"bad_sensor_frames\": %u, \"truth_stale_ticks\": %u, "
            "\"non_increasing_time\": %u, \"refused_gains\": %u}}\n",
            k->ticks, k->bad_sensor_frames, k->truth_stale_ticks, k->non_increasing_time,
            k->refused_gains);
}

int main(int argc, char **argv)
{
    fc_config *cfg = fw_app_config();
    const char *log_path = 0, *counters_path = 0;
    double link_timeout_s = 1.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : 0;
        if (strcmp(a, "--hil") == 0 || strcmp(a, "--ground") == 0) {
            if (!v)
                return usage("a link option needs a URL");
            i++;
        } else if (strcmp(a, "--design") == 0) {
            if (!v || set_design(&cfg->design, v) != 0)
                return usage("--design KEY=VALUE: a design_params field (controller/law/params.py "
                             "DesignParams) and its number(s)");
            i++;
        } else if (strcmp(a, "--geometry") == 0 && v) {
            if (strcmp(v, "paper") == 0)
                cfg->geometry = GEOM_PAPER;
            else if (strcmp(v, "px4_quad_x") == 0)
                cfg->geometry = GEOM_PX4_QUAD_X;
            else
                return usage("--geometry: paper or px4_quad_x");
            i++;
        } else if (strcmp(a, "--estimator") == 0 && v) {
            if (strcmp(v, "filter") == 0)
                cfg->estimator = FC_EST_FILTER;
            else if (strcmp(v, "truth") == 0)
                cfg->estimator = FC_EST_TRUTH;
            else
                return usage("--estimator: filter or truth");
            i++;
        } else if (strcmp(a, "--rate-hz") == 0 && v) {
            cfg->rate_hz = (int32_t)atol(v);
            i++;
        } else if (strcmp(a, "--link-timeout-s") == 0 && v) {
            link_timeout_s = atof(v);
            if (!(link_timeout_s > 0.0 && link_timeout_s <= 3600.0))
                return usage("--link-timeout-s: seconds in (0, 3600]");
            i++;
        } else if (strcmp(a, "--log") == 0 && v) {
            log_path = v;
            i++;
        } else if (strcmp(a, "--counters") == 0 && v) {
            counters_path = v;
            i++;
        } else {
            return usage("unknown option");
        }
    }
    if (board_init(argc, argv) != 0)
        return 1;
    fw_app_init();
    fw_app_set_link_timeout_us((uint32_t)(link_timeout_s * 1e6));
    if (fw_app_error()) {
        fprintf(stderr, "quadhil-fw: the flight core refused the configuration: %s\n",
                fw_app_error());
        return 1;
    }
    if (log_path) {
        if (open_log(log_path) != 0)
            return 1;
        fw_app_set_tick_hook(log_tick);
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    fprintf(stderr, "quadhil-fw: flying (HIL %s, ground %s)\n", host_board_link(BOARD_LINK_HIL)->url,
            host_board_link(BOARD_LINK_GROUND)->url[0] ? host_board_link(BOARD_LINK_GROUND)->url
                                                        : "none");
    while (!stop) {
        board_idle(fw_app_idle_us());
        fw_app_poll();
    }
    if (tick_log)
        fclose(tick_log);
    print_counters(stdout);
    fflush(stdout);
    if (counters_path) {
        FILE *f = fopen(counters_path, "w");
        if (f) {
            print_counters(f);
            fclose(f);
        }
    }
    host_board_close();
    return 0;
}
