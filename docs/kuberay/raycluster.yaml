# A RayCluster for `disn batch` (KubeRay operator, ray.io/v1).  UNTESTED: written from the
# KubeRay documentation; no Kubernetes cluster was available where this project is built.
#
# The image must hold disn with the ray extra (and s3fs or gcsfs for object storage), the same
# version on every pod, e.g. built from a checkout:
#
#   FROM rayproject/ray:2.61.0-py311-cpu
#   COPY . /src
#   RUN pip install --no-cache-dir -c /src/constraints.txt '/src[ray]' s3fs
#
# Run a batch from the head pod (or submit one with the RayJob in rayjob.yaml):
#
#   HEAD=$(kubectl get pods -l ray.io/cluster=disn,ray.io/node-type=head -o name)
#   kubectl exec -it "$HEAD" -- disn batch s3://bucket/photos/ -o s3://bucket/meshes/ \
#       --ray-address auto --skip-existing
apiVersion: ray.io/v1
kind: RayCluster
metadata:
  name: disn
spec:
  rayVersion: "2.61.0"
  headGroupSpec:
    rayStartParams:
      num-cpus: "0"          # no reconstruction workers on the head: it runs the driver only
      dashboard-host: "0.0.0.0"
    template:
      spec:
        containers:
          - name: ray-head
            image: registry.example.com/disn-ray:latest
            resources:
              requests: {cpu: "1", memory: "2Gi"}
              limits: {cpu: "1", memory: "2Gi"}
            ports:
              - {containerPort: 6379, name: gcs}
              - {containerPort: 10001, name: client}   # ray://...:10001 needs ray[client] in the image
            env:
              - {name: AWS_REGION, value: eu-west-1}    # s3fs: credentials from the pod's service account
  workerGroupSpecs:
    - groupName: cpu
      replicas: 8
      minReplicas: 1
      maxReplicas: 64
      rayStartParams: {}
      template:
        spec:
          containers:
            - name: ray-worker
              image: registry.example.com/disn-ray:latest
              # one disn worker per CPU (--cpus-per-actor 1): about 0.4 GiB each at 64-128 cells,
              # more at 256 cells; keep memory per CPU at 1 GiB or more
              resources:
                requests: {cpu: "8", memory: "8Gi"}
                limits: {cpu: "8", memory: "8Gi"}
