/* v4l2feed: plays one raw frame into a vivid instance's video output, over
 * and over, with the instance's capture node looping it back ("Loop
 * Video"), so that the capture node delivers exactly these bytes. The VM
 * tier's v4l2 case runs one for the depth node (Y16) and one for the colour
 * node (YUYV). Built static on the host, run in the guest.
 *
 *   v4l2feed CAPTURE OUTPUT FOURCC WIDTH HEIGHT FRAME.raw
 *
 * Sets the HDMI input and output to 640 x 480 (the frame's size), the same
 * format on both, Loop Video on
 * and the OSD text off on the capture node, then streams the output until
 * killed. Prints "v4l2feed: streaming <fourcc> WxH" once the first frame is
 * queued; errors name the node and the ioctl and exit 1. */
#include <errno.h>
#include <fcntl.h>
#include <linux/v4l2-dv-timings.h>
#include <linux/videodev2.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

static int xioctl(int fd, unsigned long req, void* arg) {
  int r;
  do {
    r = ioctl(fd, req, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

/* An output buffer's timestamp: now, on CLOCK_MONOTONIC (a loopback may
 * hand it on to the capture buffer). */
static void stamp(struct v4l2_buffer* b) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  b->timestamp.tv_sec = ts.tv_sec;
  b->timestamp.tv_usec = ts.tv_nsec / 1000;
}

static void die(const char* node, const char* what) {
  fprintf(stderr, "v4l2feed: %s: %s: %s\n", node, what, strerror(errno));
  exit(1);
}

/* Sets the integer control named `name` (a vivid-private one, found by name). */
static void set_control(int fd, const char* node, const char* name, int value) {
  struct v4l2_queryctrl q;
  memset(&q, 0, sizeof q);
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (xioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (strcmp((const char*)q.name, name) == 0) {
      struct v4l2_control c = {q.id, value};
      if (xioctl(fd, VIDIOC_S_CTRL, &c) < 0) {
        die(node, name);
      }
      return;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  fprintf(stderr, "v4l2feed: %s: no control named '%s'\n", node, name);
  exit(1);
}

/* vivid's HDMI output takes only standard timings (CEA-861, DMT): the
 * smallest, 640 x 480 at 59.94 Hz. */
static const struct v4l2_dv_timings kTimings = V4L2_DV_BT_CEA_640X480P59_94;

static void set_format(int fd, const char* node, enum v4l2_buf_type type, unsigned fourcc,
                       unsigned w, unsigned h) {
  struct v4l2_format f;
  memset(&f, 0, sizeof f);
  f.type = type;
  f.fmt.pix.width = w;
  f.fmt.pix.height = h;
  f.fmt.pix.pixelformat = fourcc;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd, VIDIOC_S_FMT, &f) < 0) {
    die(node, "VIDIOC_S_FMT");
  }
  if (f.fmt.pix.width != w || f.fmt.pix.height != h || f.fmt.pix.pixelformat != fourcc) {
    fprintf(stderr, "v4l2feed: %s: VIDIOC_S_FMT gave %ux%u\n", node, f.fmt.pix.width,
            f.fmt.pix.height);
    exit(1);
  }
}

int main(int argc, char** argv) {
  if (argc != 7 || strlen(argv[3]) < 3 || strlen(argv[3]) > 4) {
    fprintf(stderr, "usage: v4l2feed CAPTURE OUTPUT FOURCC WIDTH HEIGHT FRAME.raw\n");
    return 2;
  }
  const char* cap_node = argv[1];
  const char* out_node = argv[2];
  const char* f = argv[3]; /* "Y16" is "Y16 " */
  const unsigned fourcc = v4l2_fourcc(f[0], f[1], f[2], f[3] != 0 ? f[3] : ' ');
  const unsigned w = (unsigned)atoi(argv[4]);
  const unsigned h = (unsigned)atoi(argv[5]);
  if (w != kTimings.bt.width || h != kTimings.bt.height) {
    fprintf(stderr, "v4l2feed: the frame must be %ux%u (vivid's HDMI timing)\n",
            kTimings.bt.width, kTimings.bt.height);
    return 2;
  }
  FILE* in = fopen(argv[6], "rb");
  if (in == NULL) {
    die(argv[6], "fopen");
  }
  static unsigned char frame[64 << 20];
  const size_t frame_size = fread(frame, 1, sizeof frame, in);
  fclose(in);

  const int cap = open(cap_node, O_RDWR);
  if (cap < 0) {
    die(cap_node, "open");
  }
  const int out = open(out_node, O_RDWR);
  if (out < 0) {
    die(out_node, "open");
  }
  int index = 0; /* the only input and output: HDMI (vivid input_types/output_types) */
  if (xioctl(cap, VIDIOC_S_INPUT, &index) < 0) {
    die(cap_node, "VIDIOC_S_INPUT");
  }
  if (xioctl(out, VIDIOC_S_OUTPUT, &index) < 0) {
    die(out_node, "VIDIOC_S_OUTPUT");
  }
  struct v4l2_dv_timings t = kTimings;
  if (xioctl(out, VIDIOC_S_DV_TIMINGS, &t) < 0) {
    die(out_node, "VIDIOC_S_DV_TIMINGS");
  }
  t = kTimings;
  if (xioctl(cap, VIDIOC_S_DV_TIMINGS, &t) < 0) {
    die(cap_node, "VIDIOC_S_DV_TIMINGS");
  }
  set_format(cap, cap_node, V4L2_BUF_TYPE_VIDEO_CAPTURE, fourcc, w, h);
  set_format(out, out_node, V4L2_BUF_TYPE_VIDEO_OUTPUT, fourcc, w, h);
  set_control(cap, cap_node, "Loop Video", 1);
  set_control(cap, cap_node, "OSD Text Mode", 2); /* none */
  close(cap); /* lensletd opens it; the settings stay with the instance */

  struct v4l2_requestbuffers req;
  memset(&req, 0, sizeof req);
  req.count = 4;
  req.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(out, VIDIOC_REQBUFS, &req) < 0) {
    die(out_node, "VIDIOC_REQBUFS");
  }
  for (unsigned i = 0; i < req.count; ++i) {
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(out, VIDIOC_QUERYBUF, &b) < 0) {
      die(out_node, "VIDIOC_QUERYBUF");
    }
    unsigned char* map = mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, out, b.m.offset);
    if (map == MAP_FAILED) {
      die(out_node, "mmap");
    }
    memcpy(map, frame, frame_size < b.length ? frame_size : b.length);
    b.bytesused = frame_size < b.length ? (unsigned)frame_size : b.length;
    stamp(&b);
    if (xioctl(out, VIDIOC_QBUF, &b) < 0) {
      die(out_node, "VIDIOC_QBUF");
    }
  }
  enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  if (xioctl(out, VIDIOC_STREAMON, &type) < 0) {
    die(out_node, "VIDIOC_STREAMON");
  }
  printf("v4l2feed: streaming %s %ux%u\n", argv[3], w, h);
  fflush(stdout);
  for (;;) { /* every buffer back in as it is, forever */
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(out, VIDIOC_DQBUF, &b) < 0) {
      die(out_node, "VIDIOC_DQBUF");
    }
    stamp(&b);
    if (xioctl(out, VIDIOC_QBUF, &b) < 0) {
      die(out_node, "VIDIOC_QBUF");
    }
  }
}
