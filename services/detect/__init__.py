"""detect: find robots and people in RGB frames.

Pure core
---------
* :mod:`services.detect.postprocess` -- letterboxing, vectorised NMS, decoding
  of YOLOv5 / YOLOv8 / Darknet outputs into :class:`shared.messages.Box`.
* :mod:`services.detect.backends` -- the :class:`~services.detect.backends.Detector`
  interface and its three backends (builtin ONNX, darknet via OpenCV DNN,
  user ONNX via onnxruntime).
* :mod:`services.detect.share` -- which worker of N processes which frame.
* :mod:`services.detect.dataset_io` -- the YOLO/Darknet text-label dataset format.
* :mod:`services.detect.metrics` -- AP50 per class.

Thin shells
-----------
* :mod:`services.detect.service` -- ``waggle detect`` (zenoh service).
* :mod:`services.detect.tools` -- ``waggle detector train|eval|export-dataset``.
* :mod:`services.detect.bench` -- speed figures.

Training (:mod:`services.detect.train`, :mod:`services.detect.model_def`) is the
only part that imports torch (the ``train`` extra); run time needs onnxruntime only.
"""
