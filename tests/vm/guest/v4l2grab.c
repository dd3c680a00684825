/* v4l2grab: captures a few frames from a V4L2 capture node with nothing but
 * the uAPI (no lensletd code), and says how each compares with a raw frame.
 * The VM tier's v4l2 case runs it before lensletd, so that a failure there
 * tells the driver's side (vivid's loopback) from ours. Built static on the
 * host, run in the guest.
 *
 *   v4l2grab NODE FOURCC WIDTH HEIGHT FRAMES EXPECTED.raw [FPS]
 *
 * Sets the format (and the frame rate, if FPS is given, as lensletd does),
 * streams FRAMES frames with mmap buffers and prints, per frame, its
 * sequence, timestamp clock, bytes used and how many bytes differ from
 * EXPECTED.raw. Exits 0 if every frame came and was equal, 1 otherwise. */
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

static int xioctl(int fd, unsigned long req, void* arg) {
  int r;
  do {
    r = ioctl(fd, req, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

static void die(const char* node, const char* what) {
  fprintf(stderr, "v4l2grab: %s: %s: %s\n", node, what, strerror(errno));
  exit(1);
}

static const char* clock_name(unsigned flags) {
  switch (flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) {
    case V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC:
      return "monotonic";
    case V4L2_BUF_FLAG_TIMESTAMP_COPY:
      return "copy";
    default:
      return "unknown";
  }
}

int main(int argc, char** argv) {
  if (argc != 7 && argc != 8) {
    fprintf(stderr, "usage: v4l2grab NODE FOURCC WIDTH HEIGHT FRAMES EXPECTED.raw [FPS]\n");
    return 2;
  }
  const char* node = argv[1];
  const char* f = argv[2];
  if (strlen(f) < 3 || strlen(f) > 4) {
    fprintf(stderr, "v4l2grab: FOURCC has 3 or 4 letters\n");
    return 2;
  }
  const unsigned fourcc = v4l2_fourcc(f[0], f[1], f[2], f[3] != 0 ? f[3] : ' ');
  const unsigned w = (unsigned)atoi(argv[3]);
  const unsigned h = (unsigned)atoi(argv[4]);
  const int frames = atoi(argv[5]);
  FILE* in = fopen(argv[6], "rb");
  if (in == NULL) {
    die(argv[6], "fopen");
  }
  static unsigned char expected[64 << 20];
  const size_t expected_size = fread(expected, 1, sizeof expected, in);
  fclose(in);

  const int fd = open(node, O_RDWR | O_NONBLOCK);
  if (fd < 0) {
    die(node, "open");
  }
  struct v4l2_format fmt;
  memset(&fmt, 0, sizeof fmt);
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = w;
  fmt.fmt.pix.height = h;
  fmt.fmt.pix.pixelformat = fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd, VIDIOC_S_FMT, &fmt) < 0) {
    die(node, "VIDIOC_S_FMT");
  }
  printf("v4l2grab: %s: format %.4s %ux%u, %u bytes a line, %u an image\n", node,
         (const char*)&fmt.fmt.pix.pixelformat, fmt.fmt.pix.width, fmt.fmt.pix.height,
         fmt.fmt.pix.bytesperline, fmt.fmt.pix.sizeimage);
  if (argc == 8) {
    struct v4l2_streamparm parm;
    memset(&parm, 0, sizeof parm);
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = (unsigned)(atof(argv[7]) * 1000.0 + 0.5);
    if (xioctl(fd, VIDIOC_S_PARM, &parm) < 0) {
      printf("v4l2grab: %s: VIDIOC_S_PARM: %s\n", node, strerror(errno));
    } else {
      printf("v4l2grab: %s: granted %u/%u s a frame\n", node,
             parm.parm.capture.timeperframe.numerator, parm.parm.capture.timeperframe.denominator);
    }
  }
  struct v4l2_requestbuffers req;
  memset(&req, 0, sizeof req);
  req.count = 4;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd, VIDIOC_REQBUFS, &req) < 0) {
    die(node, "VIDIOC_REQBUFS");
  }
  unsigned char* maps[32];
  for (unsigned i = 0; i < req.count && i < 32; ++i) {
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd, VIDIOC_QUERYBUF, &b) < 0) {
      die(node, "VIDIOC_QUERYBUF");
    }
    maps[i] = mmap(NULL, b.length, PROT_READ, MAP_SHARED, fd, b.m.offset);
    if (maps[i] == MAP_FAILED) {
      die(node, "mmap");
    }
    if (xioctl(fd, VIDIOC_QBUF, &b) < 0) {
      die(node, "VIDIOC_QBUF");
    }
  }
  enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd, VIDIOC_STREAMON, &type) < 0) {
    die(node, "VIDIOC_STREAMON");
  }
  int equal = 0;
  for (int n = 0; n < frames; ++n) {
    struct pollfd p = {fd, POLLIN, 0};
    const int r = poll(&p, 1, 10000);
    if (r <= 0) {
      printf("v4l2grab: %s: no frame within 10 s (poll %d, revents 0x%x)\n", node, r, p.revents);
      break;
    }
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd, VIDIOC_DQBUF, &b) < 0) {
      if (errno == EAGAIN) {
        --n;
        continue;
      }
      die(node, "VIDIOC_DQBUF");
    }
    size_t differ = 0;
    const size_t size = b.bytesused < expected_size ? b.bytesused : expected_size;
    for (size_t i = 0; i < size; ++i) {
      differ += maps[b.index][i] != expected[i];
    }
    differ += (b.bytesused > expected_size ? b.bytesused : expected_size) - size;
    printf("v4l2grab: %s: frame %u at %ld.%06ld (%s clock), %u bytes, %zu differ%s\n", node,
           b.sequence, (long)b.timestamp.tv_sec, (long)b.timestamp.tv_usec, clock_name(b.flags),
           b.bytesused, differ, (b.flags & V4L2_BUF_FLAG_ERROR) ? ", ERROR flag" : "");
    equal += differ == 0;
    if (xioctl(fd, VIDIOC_QBUF, &b) < 0) {
      die(node, "VIDIOC_QBUF");
    }
  }
  (void)xioctl(fd, VIDIOC_STREAMOFF, &type);
  printf("v4l2grab: %s: %d of %d frames equal\n", node, equal, frames);
  return equal == frames ? 0 : 1;
}
