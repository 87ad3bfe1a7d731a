# An example `ray up` cluster for evobots (see docs/cluster.md): a head node that runs the
# driver (and may evaluate) and 2 to 8 worker nodes that evaluate, on AWS. Adjust the
# region, instance types and image; other clouds differ only in `provider` and
# `node_config`. Every node must run the same Python, Ray and evobots versions.
#
#   ray get-auth-token --generate        # once, on this machine: ~/.ray/auth_token
#   ray up examples/cluster.yaml
#   ray attach examples/cluster.yaml     # then, on the head:
#   evobots run quadruped-sine --executor ray --address localhost:6379 --workers 64
cluster_name: evobots

max_workers: 8

provider:
  type: aws
  region: eu-west-1
  cache_stopped_nodes: true

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: c7i.2xlarge
      ImageId: ami-0123456789abcdef0   # placeholder: an Ubuntu 24.04 image of your region
  evaluator:
    min_workers: 2
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c7i.8xlarge        # 32 vCPUs: 32 actors or 32 runs at once
      ImageId: ami-0123456789abcdef0

head_node_type: head

# Ray enforces token authentication: the same token on every node.
file_mounts:
  "~/.ray/auth_token": "~/.ray/auth_token"

setup_commands:
  - sudo apt-get update && sudo apt-get install -y python3-venv libosmesa6 ffmpeg
  - python3 -m venv ~/evobots && ~/evobots/bin/pip install -U pip
  # The same evobots everywhere: a released version, or your branch.
  - ~/evobots/bin/pip install "evobots[ray,postgres] @ git+https://github.com/YOUR/evobots@main"
  - grep -q evobots/bin ~/.bashrc || echo 'export PATH=~/evobots/bin:$PATH' >> ~/.bashrc

head_start_ray_commands:
  - ~/evobots/bin/ray stop
  - ~/evobots/bin/ray start --head --port=6379 --disable-usage-stats
    --autoscaling-config=~/ray_bootstrap_config.yaml

worker_start_ray_commands:
  - ~/evobots/bin/ray stop
  - ~/evobots/bin/ray start --address=$RAY_HEAD_IP:6379 --disable-usage-stats
