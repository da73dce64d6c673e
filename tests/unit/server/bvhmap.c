/*
 * tests/unit/server/bvhmap.c - POST /v1/bvh's mapping (server/bvhmap.c): the JSON it returns
 * for a rig no built-in table fits reads back (core's motion JSON reader skips the extra keys)
 * as exactly the frames `mdc convert` gives through the same table, with the automatic
 * mapping's explanation; a built-in rig names its table; a skeleton that is not humanoid is a
 * 422 whose text names the missing chain; a broken file is a 422 naming the line.
 */
#include "../../../server/bvhmap.c"
#include "../../../server/log.c"
#include "../../../server/metrics.c"

#include "testutil.h"

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t) n + 1);
    if (fread(s, 1, (size_t) n, f) != (size_t) n) n = 0;
    s[n] = 0;
    fclose(f);
    *len = (size_t) n;
    return s;
}

static void check_same(const char *file) {
    size_t len = 0;
    char *text = slurp(t_path(t_source_dir(), file), &len);
    T_CHECK(text != NULL, "%s unreadable", file);
    if (!text) return;
    char *json = NULL;
    size_t jl = 0;
    unsigned status = 0;
    int rc = srv_bvhmap_run(text, len, &json, &jl, &status);
    T_CHECK(rc == MDC_OK && status == 200 && json, "%s: rc %d status %u: %.200s", file, rc,
            status, json ? json : "");
    mdc_error_t err = {{0}};
    mdc_motion_t *got = NULL, *want = NULL;
    if (json) T_CHECK(mdc_motion_parse_json(json, jl, &got, &err) == MDC_OK, "%s", err.msg);
    mdc_bvh_t *b = NULL;
    const mdc_skelmap_t *map = NULL;
    T_CHECK(mdc_bvh_parse(text, len, &b, &err) == MDC_OK &&
                mdc_skelmap_detect(b, &map, &err) == MDC_OK &&
                mdc_bvh_to_motion(b, map, 0, &want, &err) == MDC_OK,
            "%s", err.msg);
    if (got && want) {
        int same = got->n_frames == want->n_frames && got->n_joints == want->n_joints &&
                   got->rate == want->rate &&
                   !memcmp(got->pos, want->pos,
                           (size_t) want->n_frames * want->n_joints * 3 * sizeof(float));
        printf("        %-34s %d frames at %g Hz, table %s, %zu bytes of JSON: %s\n", file,
               got->n_frames, got->rate, map->name, jl, same ? "bit-exact" : "DIFFERENT");
        T_CHECK(same, "%s: served frames differ from core's", file);
        char want_name[80];
        snprintf(want_name, sizeof want_name, "{\"name\":\"%s\"", map->name);
        T_CHECK(!strncmp(json, want_name, strlen(want_name)), "%s: %.60s", file, json);
        if (!strcmp(map->name, "auto"))
            T_CHECK(strstr(json, "\"naming\":") && strstr(json, "\"up\":\"+") &&
                        strstr(json, "pelvis <- mean "),
                    "%s: no explanation", file);
    }
    mdc_motion_free(got);
    mdc_motion_free(want);
    mdc_bvh_free(b);
    free(json);
    free(text);
}

static void test_served_equals_core(void) {
    check_same("tests/data/rigs/mixamo.bvh");
    check_same("tests/data/rigs/xsens_mvn.bvh");
    check_same("tests/data/rigs/unity_humanoid.bvh");
}

/* A real CMU clip picks the built-in table (skipped when the clip is absent). */
static void test_served_cmu_clip(void) {
    const char *cmu = t_path(t_shared_dir(), "data/cmu/train/03/03_01.bvh");
    if (t_file_exists(cmu)) {
        size_t len = 0;
        char *text = slurp(cmu, &len), *json = NULL;
        size_t jl = 0;
        unsigned status = 0;
        srv_bvhmap_run(text, len, &json, &jl, &status);
        T_CHECK(status == 200 && json && !strncmp(json, "{\"name\":\"cmu-daz\"", 17),
                "CMU clip: status %u %.60s", status, json ? json : "");
        printf("        %s: status %u, table cmu-daz\n", cmu, status);
        free(json), free(text);
    } else {
        T_SKIP_CASE("%s absent; the built-in case was not checked", cmu);
    }
}

static void test_refusals(void) {
    size_t len = 0;
    char *text = slurp(t_path(t_source_dir(), "tests/data/rigs/bad_no_legs.bvh"), &len);
    char *json = NULL;
    size_t jl = 0;
    unsigned status = 0;
    int rc = text ? srv_bvhmap_run(text, len, &json, &jl, &status) : MDC_EIO;
    T_CHECK(rc == MDC_ENOTFOUND && status == 422 && json && strstr(json, "no legs found") &&
                strstr(json, "--skeleton FILE"),
            "rc %d status %u: %s", rc, status, json ? json : "");
    printf("        bad_no_legs.bvh: %u %.120s...\n", status, json ? json : "");
    free(json), free(text);
    static const char broken[] = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n";
    rc = srv_bvhmap_run(broken, sizeof broken - 1, &json, &jl, &status);
    T_CHECK(rc == MDC_EPARSE && status == 422 && json && strstr(json, "bvh line"), "%d %u %s",
            rc, status, json ? json : "");
    printf("        broken BVH: %u %s", status, json ? json : "");
    free(json);
}

int main(void) {
    T_RUN(test_served_equals_core);
    T_RUN(test_served_cmu_clip);
    T_RUN(test_refusals);
    return T_DONE();
}
